#!/usr/bin/env python3
"""How far the prior data's skill ends are from the task data's starts, per state dimension, in
standard deviations of both datasets' observations (the scale the learners' inputs are
standardised by): Q-learning can only stitch a skill to the task if the skill ends where the task
starts. Per prior policy whose episodes end in the task's start situation (by default the
drawer's two opening skills), over its successful episodes' last states (`episode_lengths`).
Then how often the prior's training transitions (each episode up to its script's end) beside the
task's start pose — end-effector within 1 cm of it, |qx| + |qz| of its quaternion below 0.05 —
press "neutral" (action dimension 7 > 0.5), an action that does nothing there. Last, where the
skill ends leave the target along the drawer's axis (its y, observation dimension 12) against
the range of the task data's starts: a target the opening moved beyond the positions the task data
grasped from is a start the task's grasp has not been shown.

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


def successful_ends(name):
    """The last states of the policy's successful episodes (each episode's last transition's next state)."""
    sel = ok & (prior["episode_policy"] == names.index(name))
    last = (prior["episode_starts"] + prior["episode_lengths"] - 1)[sel]
    return prior["observations"][prior["next_obs_index"][last]]


for name in wanted:
    ends = successful_ends(name)
    d = (ends.mean(0) - starts.mean(0)) / sd
    k = int(np.abs(d).argmax())
    print(f"{name}: {len(ends)} successful episodes; mean end - mean task start, largest {d[k]:+.3f} sd at dimension {k}")
    print("  " + " ".join(f"{v:+.3f}" for v in d))

ee, quat_xz = starts[:, 0:3].mean(0), [4, 6]
rows, _, _ = training_rows(prior)
o = prior["observations"][prior["obs_index"][rows]]
near = (np.linalg.norm(o[:, 0:3] - ee, axis=1) < 0.01) & (np.abs(o[:, quat_xz]).sum(1) < 0.05)
press = prior["actions"][rows[near], 7] > 0.5
shown = f"{press.mean():.3f}" if near.any() else "n/a"
print(f"prior transitions beside the task's start pose: {near.sum()}, pressing neutral: {shown}")

TARGET_Y = 12  # 9 robot numbers, then the drawer task's state_names (src/env/drawer.rs): target_y is 12
lo, hi = starts[:, TARGET_Y].min(), starts[:, TARGET_Y].max()
print(f"target y at the task data's starts: mean {starts[:, TARGET_Y].mean():.4f}, range {lo:.4f}-{hi:.4f} m")
for name in wanted:
    y = successful_ends(name)[:, TARGET_Y]
    print(f"  {name}'s successful ends: mean {y.mean():.4f}, sd {y.std():.4f}; below the range {np.mean(y < lo):.0%}, above {np.mean(y > hi):.0%}")
