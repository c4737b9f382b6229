#!/usr/bin/env python3
"""How far the prior data's skill ends are from the task data's starts, per state dimension, in
standard deviations of both datasets' observations (the scale the learners' inputs are
standardised by): Q-learning can only stitch a skill to the task if the skill ends where the task
starts. Per prior policy whose episodes end in the task's start situation (by default the
drawer's two opening skills), over its successful episodes' last states (`episode_lengths`).
Then how often the prior's training transitions (each episode up to its script's end) beside the
task's start pose — end-effector within 1 cm of it, |qx| + |qz| of its quaternion below 0.05 —
press "neutral" (action dimension 7 > 0.5), an action that does nothing there.

    PYTHONPATH=.deps/numpy python3 scripts/skill_ends.py runs/drawer_state/data/prior-*.npz runs/drawer_state/data/task-*.npz [POLICY ...]
"""
import sys

import numpy as np

from prior_rows import input_sd, metadata, training_rows

prior, task = np.load(sys.argv[1]), np.load(sys.argv[2])
meta = metadata(prior)
names = [p["name"] for p in meta["policies"]]
wanted = sys.argv[3:] or ["drawer_open", "close_top_open_bottom"]
sd = input_sd(prior, task)
starts = task["observations"][task["obs_index"][task["episode_starts"]]]
ok = prior["episode_success"].astype(bool)
for name in wanted:
    sel = ok & (prior["episode_policy"] == names.index(name))
    last = (prior["episode_starts"] + prior["episode_lengths"] - 1)[sel]
    ends = prior["observations"][prior["next_obs_index"][last]]
    d = (ends.mean(0) - starts.mean(0)) / sd
    k = int(np.abs(d).argmax())
    print(f"{name}: {sel.sum()} successful episodes; mean end - mean task start, largest {d[k]:+.3f} sd at dimension {k}")
    print("  " + " ".join(f"{v:+.3f}" for v in d))

ee, quat_xz = starts[:, 0:3].mean(0), [4, 6]
rows, _, _ = training_rows(prior)
o = prior["observations"][prior["obs_index"][rows]]
near = (np.linalg.norm(o[:, 0:3] - ee, axis=1) < 0.01) & (np.abs(o[:, quat_xz]).sum(1) < 0.05)
press = prior["actions"][rows[near], 7] > 0.5
print(f"prior transitions beside the task's start pose: {near.sum()}, pressing neutral: {press.mean():.3f}")
