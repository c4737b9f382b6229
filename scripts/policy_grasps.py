#!/usr/bin/env python3
"""Where a learned drawer policy's grasps of the target close, per episode of a recorded rollout
(`cog rollout --task drawer ... --no-frames --out DIR`): at the first step whose gripper command
closes (a6 below -0.5) with the end-effector within 3 cm of the target's centre in x and y, the
end-effector's offset from that centre (x, y, z, m), then for the episodes that took the target
(`target_taken` at some step) and those that did not, apart, the mean, std and 10/50/90th
percentiles of each offset and how many closed more than 2 cm above the centre or more than 1 cm
off it in y — the same figures as `scripts/task_grasps.py` gives for the scripted task data —
and two of the approach: the offset in y at the first step that came within 5 cm above the
target's centre (where the descent to the close was), and how many steps after the close the
policy first commands a lift (a2 above 0.5). Episodes with no such close are counted apart. Reads DIR/episode_*/steps.csv (standard library
only).

    python3 scripts/policy_grasps.py DIR [DIR ...]
"""
import csv
import statistics as st
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from task_grasps import pct  # noqa: E402


def main(dirs):
    for d in dirs:
        rows = {True: [], False: []}
        no_close = {True: 0, False: 0}
        for ep in sorted(Path(d).glob("episode_*/steps.csv")):
            steps = list(csv.DictReader(open(ep)))
            taken = any(float(r["target_taken"]) > 0.5 for r in steps)
            off, dy5 = None, None
            for k, r in enumerate(steps):
                dx, dy, dz = (float(r["s_ee_" + a]) - float(r["s_target_" + a]) for a in "xyz")
                if dy5 is None and dz < 0.05:
                    dy5 = dy
                if float(r["a6"]) < -0.5 and abs(dx) < 0.03 and abs(dy) < 0.03:
                    lift = next((j - k for j in range(k, len(steps)) if float(steps[j]["a2"]) > 0.5), len(steps) - k)
                    off = [dx, dy, dz, dy5 if dy5 is not None else dy, lift]
                    break
            if off is None:
                no_close[taken] += 1
            else:
                rows[taken].append(off)
        n = sum(len(v) for v in rows.values()) + sum(no_close.values())
        print(f"{d}: {n} episodes, {len(rows[True]) + no_close[True]} took the target; "
              f"no close near the target: {no_close[True]} of those, {no_close[False]} of the others")
        for ok, name in ((True, "taken"), (False, "not taken")):
            r = rows[ok]
            if not r:
                print(f"  {name}: no closes near the target")
                continue
            print(f"  {name}: {len(r)} closes near the target; offset from its centre (m):")
            for k, lab in enumerate(["dx", "dy", "dz", "dy at 5 cm above", "steps to the lift"]):
                xs = [x[k] for x in r]
                sd = st.pstdev(xs) if len(xs) > 1 else 0.0
                print(f"    {lab:17s} mean {st.mean(xs):+.4f} std {sd:.4f}  p10/50/90 "
                      f"{pct(xs, 0.1):+.3f} {pct(xs, 0.5):+.3f} {pct(xs, 0.9):+.3f}")
            high = sum(x[2] > 0.02 for x in r) / len(r)
            side = sum(abs(x[1]) > 0.01 for x in r) / len(r)
            print(f"    closed more than 2 cm above the centre: {high:.2f}; more than 1 cm off in y: {side:.2f}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
