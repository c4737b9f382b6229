#!/usr/bin/env python3
"""How close a policy's gripper commands come to the environment's thresholds. For each rollout
folder (`cog rollout`, or a run's `rollouts/METHOD/CONDITION`), per episode: the lowest gripper
command (a6) the policy gave while its gripper was open (towards closing: below -0.5 closes) and
the highest while it was shut (towards opening: above +0.5 opens), the step of each peak, whether
it crossed, and whether the episode ended solved. A deterministic policy that stops at the cube
or over the tray with a peak just short of the threshold stays there for the rest of the episode
(results/README.md, session 25).

With `--data FILE.npz` (a dataset; repeat for several) it first prints how the data close and
open the gripper: such commands per episode, and how many transitions with the gripper in the
same state lie within 2 cm (end-effector) of a command's state, with how many of them are the
command.

    python3 scripts/gripper_peaks.py [--data FILE.npz]... DIR...

Rollouts: standard library only; `--data` needs numpy (PYTHONPATH=.deps/numpy). Note that the
prior's transitions are counted over whole episodes here, its idle hold included.
"""
import csv
import sys
from pathlib import Path

THRESHOLD = 0.5  # the environment opens for a6 above +0.5 and closes below -0.5 (src/env/robot.rs)


def data_summary(path):
    import numpy as np

    from prior_rows import metadata

    d = np.load(path)
    layout = metadata(d)["observation_layout"]
    obs = d["observations"][d["obs_index"]]
    pos = obs[:, [layout.index(k) for k in ("ee_x", "ee_y", "ee_z")]]
    is_open = obs[:, layout.index("gripper_open")] > 0.5
    a6 = d["actions"][:, 6]
    print(f"{path}: {len(d['episode_starts'])} episodes")
    for word, cmd, state in (("close", a6 < -THRESHOLD, is_open), ("open", a6 > THRESHOLD, ~is_open)):
        if not cmd.any():
            print(f"  no {word} commands")
            continue
        per_ep = [int(cmd[s:s + n].sum()) for s, n in zip(d["episode_starts"], d["episode_lengths"])]
        counts = {k: per_ep.count(k) for k in sorted(set(per_ep))}
        near = np.array([np.min(np.linalg.norm(pos[cmd] - p, axis=1)) < 0.02 for p in pos])
        print(f"  {word} commands per episode (count: episodes) {counts}, values {a6[cmd].min():+.2f} to {a6[cmd].max():+.2f}; "
              f"transitions within 2 cm (end-effector) of {'a' if word == 'close' else 'an'} {word} command's state with the gripper "
              f"{'open' if word == 'close' else 'shut'}: {int((near & state).sum())}, of them {word} commands: {int((near & state & cmd).sum())}")


def rollout_summary(folder):
    for ep in sorted(Path(folder).glob("episode_*")):
        rows = list(csv.DictReader(open(ep / "steps.csv")))
        parts = []
        # Towards closing while open (the grasp), towards opening while shut (the place).
        for state, pick, sign, word in ((1, min, -1, "lowest a6 while open"), (0, max, 1, "highest a6 while shut")):
            sel = [r for r in rows if (float(r["s_gripper_open"]) > 0.5) == bool(state)]
            if sel:
                peak = pick(sel, key=lambda r: float(r["a6"]))
                crossed = any(sign * float(r["a6"]) > THRESHOLD for r in sel)
                parts.append(f"{word} {float(peak['a6']):+.3f} at step {peak['t']} (crossed {sign * THRESHOLD:+.1f}: {'yes' if crossed else 'no'})")
        print(f"{folder} {ep.name}: {'; '.join(parts)}; solved at the end: {rows[-1]['success']}")


args = sys.argv[1:]
if not args:
    sys.exit(__doc__)
while args and args[0] == "--data":
    data_summary(args[1])
    args = args[2:]
for a in args:
    rollout_summary(a)
