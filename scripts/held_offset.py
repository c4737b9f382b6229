#!/usr/bin/env python3
"""Where the prior data's successful scripted grasps leave the cube in the gripper: the cube's
centre minus site ee at each successful episode's script end (the arm back at neutral, waist 0),
along world x (the pads' plane) and vertically, as "mean std p5 p95" in metres — the numbers of
the scene's `held_offset_along` / `held_offset_down` (mjcf/pick_place.xml).

    PYTHONPATH=.deps/numpy python3 scripts/held_offset.py runs/pick_place_state/data/prior-*.npz [task-*.npz]

State layout (src/env): ee_x ee_y ee_z, 4 ee quaternion, finger opening, gripper flag, then the
task's object_x object_y object_z and 4 object quaternion.
"""
import sys

import numpy as np

d = np.load(sys.argv[1])
ok = d["episode_success"].astype(bool)
last = (d["episode_starts"] + d["episode_lengths"] - 1)[ok]
s = d["observations"][d["next_obs_index"][last]]
off = s[:, 9:12] - s[:, 0:3]
print(f"{ok.sum()} successful grasps")
for name, v in (("held_offset_along", off[:, 0]), ("held_offset_down", off[:, 2])):
    p5, p95 = np.percentile(v, [5, 95])
    print(f'{name}: "{v.mean():.4f} {v.std():.4f} {p5:.4f} {p95:.4f}"')

# With the task dataset as a second argument: how far the task's start states are from those
# grasp-end states, per state dimension, in standard deviations of both datasets' observations.
if len(sys.argv) > 2:
    t = np.load(sys.argv[2])
    t0 = t["observations"][t["obs_index"][t["episode_starts"]]]
    sd = np.maximum(np.concatenate([d["observations"], t["observations"]]).std(0), 1e-2)
    print("task start minus grasp end, mean, in std:", np.round((t0.mean(0) - s.mean(0)) / sd, 3))
    print("largest |difference| in mean:", round(float(np.abs((t0.mean(0) - s.mean(0)) / sd).max()), 3))
