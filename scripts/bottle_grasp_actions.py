#!/usr/bin/env python3
"""What the drawer prior does with the fingers open around the standing bottle, where its grasp
closes: the training transitions (each episode up to its script's end) with the latch open
(finger half-opening above 3.4 cm), the end-effector within 2 cm (xy) of the bottle and below
9 cm, the bottle where its episode started and standing (centre within 5 mm of its resting
height). Split by action — close (gripper action below −0.5) or not — and, of those that do not
close, pressing (z command below −0.2 and the end-effector moving less than 1 mm: the palm on the
bottle's top) or descending. Then the same split for the end-effector below 7.45 cm, within 0.5 mm
of where the palm meets the standing bottle's top (7.5 cm: the bottle is 10 cm tall, the palm
2.5 cm above the end-effector), with the mean gripper command there: a unimodal actor fitted
there commands about that mean, and the latch closes only below −0.5. Last, how many steps each
bottle move pressed. Scripts version 15 closes before that height (results/README.md, session 20).

    PYTHONPATH=.deps/numpy:scripts python3 scripts/bottle_grasp_actions.py runs/drawer_v14_blocked2_cog/data/prior-*.npz
"""
import sys

import numpy as np

from prior_rows import metadata, print_parts, training_rows

PALM_REACH = 0.0745

prior = np.load(sys.argv[1])
layout = metadata(prior)["observation_layout"]
ix = {k: layout.index(k) for k in ["ee_x", "ee_y", "ee_z", "finger_opening", "obstruction_x", "obstruction_y", "obstruction_z"]}
rows, ep, step = training_rows(prior)
o, a = prior["observations"][prior["obs_index"][rows]], prior["actions"][rows]
o2 = prior["observations"][prior["next_obs_index"][rows]]
starts = prior["observations"][prior["obs_index"][prior["episode_starts"]]]
rest_z = np.median(starts[:, ix["obstruction_z"]])
dxy = np.hypot(o[:, ix["ee_x"]] - o[:, ix["obstruction_x"]], o[:, ix["ee_y"]] - o[:, ix["obstruction_y"]])
moved = np.hypot(o[:, ix["obstruction_x"]] - starts[ep, ix["obstruction_x"]], o[:, ix["obstruction_y"]] - starts[ep, ix["obstruction_y"]])
z = o[:, ix["ee_z"]]
sel = (o[:, ix["finger_opening"]] > 0.034) & (dxy < 0.02) & (z < 0.09) & (moved < 0.02) & (np.abs(o[:, ix["obstruction_z"]] - rest_z) < 0.005)
close = a[:, 6] < -0.5
still = np.abs(o2[:, ix["ee_z"]] - z) < 0.001
press = ~close & (a[:, 2] < -0.2) & still
descend = ~close & (a[:, 2] < -0.2) & ~still
parts = [("close", close), ("pressing", press), ("descending", descend), ("other", ~close & ~press & ~descend)]
print(f"prior transitions with the fingers open around the standing bottle (ee within 2 cm, below 9 cm): {sel.sum()} of {len(rows)}")
print_parts(prior, ep, sel, parts)
low = sel & (z < PALM_REACH)
print(f"of them with the end-effector below {PALM_REACH} m (the palm on the bottle's top): {low.sum()}")
print_parts(prior, ep, low, parts)
if low.any():
    print(f"  mean gripper command there {a[low, 6].mean():+.2f}, mean z command {a[low, 2].mean():+.2f}")
moves = np.unique(ep[sel])
per_move = np.bincount(ep[sel & press], minlength=len(prior["episode_lengths"]))[moves]
print(f"bottle moves by steps pressing ({len(moves)} moves): " + ", ".join(f"{k}: {c}" for k, c in enumerate(np.bincount(per_move)) if c))
