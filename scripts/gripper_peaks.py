#!/usr/bin/env python3
"""How close a policy's gripper command comes to opening. For each rollout folder (`cog rollout`,
or a run's `rollouts/METHOD/CONDITION`), per episode: the highest gripper command (a6) the
policy gave while its gripper was shut, the step of that peak, whether it ever crossed the
environment's open threshold (a6 > 0.5) and whether the episode ended solved. A deterministic
policy that stops at the tray with a peak just under 0.5 holds the object there for the rest of
the episode (results/README.md, session 25).

With `--data TASK.npz` (a pick-place task dataset) it first prints how the data open: open
commands per episode, and how many shut-gripper transitions lie within 2 cm (end-effector) of an
open command's state, with how many of them are open commands.

    python3 scripts/gripper_peaks.py [--data TASK.npz] DIR...

Rollouts: standard library only; `--data` needs numpy (PYTHONPATH=.deps/numpy).
"""
import csv
import sys
from pathlib import Path

OPEN = 0.5  # the environment opens the gripper for a6 above this (src/env/robot.rs)


def data_summary(path):
    import json

    import numpy as np

    d = np.load(path)
    layout = json.loads(bytes(d["metadata"]).decode())["observation_layout"]
    ee = [layout.index(k) for k in ("ee_x", "ee_y", "ee_z")]
    shut = d["observations"][d["obs_index"]][:, layout.index("gripper_open")] < 0.5
    pos = d["observations"][d["obs_index"]][:, ee]
    a6 = d["actions"][:, 6]
    opens = a6 > OPEN
    per_ep = [int(opens[s:s + n].sum()) for s, n in zip(d["episode_starts"], d["episode_lengths"])]
    counts = {k: per_ep.count(k) for k in sorted(set(per_ep))}
    near = np.array([np.min(np.linalg.norm(pos[opens] - p, axis=1)) < 0.02 for p in pos])
    print(f"{path}: {len(per_ep)} episodes; open commands per episode (count: episodes) {counts}; "
          f"open values {a6[opens].min():.2f} to {a6[opens].max():.2f}")
    print(f"  shut-gripper transitions within 2 cm of an open command's state: {int((near & shut).sum())}, "
          f"of them open commands: {int((near & shut & opens).sum())}")


def rollout_summary(folder):
    for ep in sorted(Path(folder).glob("episode_*")):
        rows = list(csv.DictReader(open(ep / "steps.csv")))
        shut = [r for r in rows if float(r["s_gripper_open"]) < 0.5]
        if not shut:
            print(f"{folder} {ep.name}: the gripper was never shut")
            continue
        peak = max(shut, key=lambda r: float(r["a6"]))
        crossed = any(float(r["a6"]) > OPEN for r in shut)
        print(f"{folder} {ep.name}: peak a6 while shut {float(peak['a6']):.3f} at step {peak['t']}; "
              f"crossed {OPEN}: {'yes' if crossed else 'no'}; solved at the end: {rows[-1]['success']}")


args = sys.argv[1:]
if not args:
    sys.exit(__doc__)
if args[0] == "--data":
    data_summary(args[1])
    args = args[2:]
for a in args:
    rollout_summary(a)
