#!/usr/bin/env python3
"""Pick-place's grasp decisions along training: for each checkpoint that a run with `[training]
keep_checkpoints = true` kept, `cog q-profile CONFIG --seed S --step N`'s "grasp decisions" row
for the data's open-finger states 0-0.5 cm above the cube (the prior's, then the task's), one
line per step: how often the data close there, how often the actor's mode closes, its mean
gripper command, its spread (sigma before the tanh) and how often its samples close, min Q of
its action and of its action with the gripper closed (-0.75), and where along the gripper sweep
(g = -1 ... +1, the rest of the actor's action kept) Q is highest. Also whether that sweep has
a dip between its two ends' best points (a valley between "keep" and the close).

    python3 scripts/grasp_decisions_along.py CONFIG SEED [COG]

COG is the `cog` binary (default target/release/cog). Standard library only.
"""
import re
import subprocess
import sys
from pathlib import Path

SWEEP = [-1.0, -0.8, -0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6, 0.8, 1.0]


def kept_steps(config, seed, cog):
    # The error for a step that was not kept lists those that were.
    r = subprocess.run([cog, "q-profile", config, "--seed", str(seed), "--step", "0"], capture_output=True, text=True)
    m = re.search(r"kept: ([0-9, ]+)\)", r.stderr)
    if not m:
        sys.exit(f"{config} seed {seed}: no kept checkpoints ({r.stderr.strip()})")
    return [int(s) for s in m.group(1).split(", ")]


def rows(text, data):
    """The 0.0-0.5 cm row of the grasp-decisions table and the sweep of `data` ("prior"/"task")."""
    lines = text.splitlines()
    start = next((i for i, l in enumerate(lines) if l.startswith(f"grasp decisions ({data} data")), None)
    if start is None:
        return None, None
    row = sweep = None
    for l in lines[start + 2:]:
        if l.startswith("grasp decisions") or l.startswith("the checkpoint's own"):
            break
        if l.startswith("0.0-0.5 cm |"):
            cells = [c.strip() for c in l.split("|")]
            if row is None:
                row = cells
            else:
                sweep = [float(x) for x in cells[1].split()]
    return row, sweep


def valley(sweep):
    """Depth of the deepest dip between the best close (g < -0.5) and the best of g >= -0.4."""
    close = max(range(3), key=lambda i: sweep[i])
    rest = max(range(3, len(sweep)), key=lambda i: sweep[i])
    between = min(sweep[close:rest + 1])
    return min(sweep[close], sweep[rest]) - between


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    config, seed = sys.argv[1], int(sys.argv[2])
    cog = sys.argv[3] if len(sys.argv) > 3 else "target/release/cog"
    if not Path(cog).exists():
        sys.exit(f"{cog}: no such binary (cargo build --release)")
    profiles = {}
    for n in kept_steps(config, seed, cog):
        r = subprocess.run([cog, "q-profile", config, "--seed", str(seed), "--step", str(n)], capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(r.stderr.strip())
        profiles[n] = r.stdout
    for data in ["prior", "task"]:
        print(f"seed {seed}, {data} data, open fingers 0-0.5 cm above the cube:")
        print("step | rows | data close | mode closes | mode g | sigma | samples close | Q(pi) | Q(pi, close) | best g | valley")
        for n, text in profiles.items():
            row, sweep = rows(text, data)
            if row is None or sweep is None:
                print(f"{n} | (no such rows)")
                continue
            # height | rows | data closes | policy closes | policy gripper | Q(a, close) | Q(a, open) | Q(pi) | Q(pi, close) | sigma | samples close
            best = SWEEP[max(range(len(sweep)), key=lambda i: sweep[i])]
            print(f"{n} | {row[1]} | {row[2]} | {row[3]} | {row[4]} | {row[9]} | {row[10]} | {row[7]} | {row[8]} | {best:+.1f} | {valley(sweep):.2f}")
        print()


if __name__ == "__main__":
    main()
