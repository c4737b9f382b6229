#!/usr/bin/env python3
"""What the drawer prior does while it holds the bottle on the table: its training transitions
(each episode up to its script's end) with the gripper closed, the end-effector within 2 cm (xy)
of the bottle and the bottle still standing on the table (its centre within 5 mm of its resting
height), split by action — near-still (translation command shorter than 0.3), a lift (z command
≥ 0.3), something else — with each part's count per prior skill, then the same split for the
bottle where its episode started (within 2 cm: the grasp's squeeze) and elsewhere (the put-down
in the box). The grasp's are the states where COG's actor stalls from blocked 2 (results/README.md,
session 12): a unimodal policy fitted to them commands about their average there. Last, over the
bottle moves' episodes, how many steps lie from the grasp's close command (gripper action below
−0.5) to its first lift command (z action above 0.5).

    PYTHONPATH=.deps/numpy python3 scripts/squeeze_actions.py runs/drawer_state_v11_cog_bc/data/prior-*.npz
"""
import sys

import numpy as np

from prior_rows import metadata, print_parts, training_rows

prior = np.load(sys.argv[1])
meta = metadata(prior)
layout = meta["observation_layout"]
ix = {k: layout.index(k) for k in ["ee_x", "ee_y", "gripper_open", "obstruction_x", "obstruction_y", "obstruction_z"]}
rows, ep, step = training_rows(prior)
o, a = prior["observations"][prior["obs_index"][rows]], prior["actions"][rows]
starts = prior["observations"][prior["obs_index"][prior["episode_starts"]]]
rest_z = np.median(starts[:, ix["obstruction_z"]])
dxy = np.hypot(o[:, ix["ee_x"]] - o[:, ix["obstruction_x"]], o[:, ix["ee_y"]] - o[:, ix["obstruction_y"]])
sel = (o[:, ix["gripper_open"]] < 0.5) & (dxy < 0.02) & (np.abs(o[:, ix["obstruction_z"]] - rest_z) < 0.005)
move = np.linalg.norm(a[:, 0:3], axis=1)
still, lift = move < 0.3, (move >= 0.3) & (a[:, 2] >= 0.3)
print(f"prior transitions holding the bottle on the table (gripper closed, within 2 cm, bottle within 5 mm of its resting height {rest_z:.3f}): {sel.sum()} of {len(rows)}")
print_parts(prior, ep, sel, [("near-still", still), ("lift", lift), ("other", ~still & ~lift)])
if sel.any():
    print(f"  mean action there: " + " ".join(f"{v:+.2f}" for v in a[sel].mean(0)))
moved = np.hypot(o[:, ix["obstruction_x"]] - starts[ep, ix["obstruction_x"]], o[:, ix["obstruction_y"]] - starts[ep, ix["obstruction_y"]])
for label, where in [("where the bottle started (moved < 2 cm: the grasp)", moved < 0.02), ("elsewhere (the put-down)", moved >= 0.02)]:
    k = sel & where
    print(f"{label}: {k.sum()}, near-still {(k & still).sum()}, lift {(k & lift).sum()}")
names = [p["name"] for p in meta["policies"]]
gaps = []
for e in np.flatnonzero(prior["episode_policy"] == names.index("move_obstruction")):
    acts = a[ep == e]  # the episode's training transitions, in order
    closes = np.flatnonzero(acts[:, 6] < -0.5)
    lifts = np.flatnonzero(acts[:, 2] > 0.5)
    lifts = lifts[lifts > closes[0]] if len(closes) else lifts[:0]
    if len(lifts):
        gaps.append(int(lifts[0] - closes[0]))
counts = np.bincount(gaps) if gaps else np.zeros(1, int)
print(f"bottle moves, steps from the close to the first lift ({len(gaps)} grasps): " + ", ".join(f"{k}: {c}" for k, c in enumerate(counts) if c))
