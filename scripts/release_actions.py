#!/usr/bin/env python3
"""What the drawer prior does right after it sets the bottle down: its training transitions (each
episode up to its script's end) with the gripper open, the end-effector within 2 cm (xy) of the
bottle and below `retreat` above its centre (the fingers still around it), the bottle standing
(centre within 5 mm of its resting height) at least 2 cm from where its episode started (the
put-down, not the approach), split by action — near-still (translation command shorter than 0.3),
a lift (z command ≥ 0.3), something else — with each part's count per prior skill, then the same
split for fingers still opening and fully open (finger opening within 1 mm of the selection's 90th percentile). These
are the states where COG's actor stalls from blocked 2 on its own prior (results/README.md,
session 19): to scripts version 13 the bottle moves' put-down waited 4 steps open before it rose
(`motion::put_down_body`), so a state-based policy saw still and lifting actions at the same
state; version 14 rises once the fingers have stopped opening. Last, over the bottle moves' episodes, how many steps lie from the open command (gripper
action above 0.5) to the first lift command (z action above 0.5).

    PYTHONPATH=.deps/numpy:scripts python3 scripts/release_actions.py runs/drawer_v13_blocked2_only/data/prior-*.npz
"""
import sys

import numpy as np

from prior_rows import metadata, print_parts, training_rows

retreat = 0.04
prior = np.load(sys.argv[1])
meta = metadata(prior)
layout = meta["observation_layout"]
ix = {k: layout.index(k) for k in ["ee_x", "ee_y", "ee_z", "gripper_open", "finger_opening", "obstruction_x", "obstruction_y", "obstruction_z"]}
rows, ep, step = training_rows(prior)
o, a = prior["observations"][prior["obs_index"][rows]], prior["actions"][rows]
starts = prior["observations"][prior["obs_index"][prior["episode_starts"]]]
rest_z = np.median(starts[:, ix["obstruction_z"]])
dxy = np.hypot(o[:, ix["ee_x"]] - o[:, ix["obstruction_x"]], o[:, ix["ee_y"]] - o[:, ix["obstruction_y"]])
moved = np.hypot(o[:, ix["obstruction_x"]] - starts[ep, ix["obstruction_x"]], o[:, ix["obstruction_y"]] - starts[ep, ix["obstruction_y"]])
sel = ((o[:, ix["gripper_open"]] > 0.5) & (dxy < 0.02) & (o[:, ix["ee_z"]] < o[:, ix["obstruction_z"]] + retreat)
       & (np.abs(o[:, ix["obstruction_z"]] - rest_z) < 0.005) & (moved >= 0.02))
move = np.linalg.norm(a[:, 0:3], axis=1)
still, lift = move < 0.3, (move >= 0.3) & (a[:, 2] >= 0.3)
print(f"prior transitions just after the bottle's put-down (gripper open, within 2 cm, end-effector below {retreat} m above the bottle's centre, "
      f"bottle standing at its resting height {rest_z:.3f} and moved >= 2 cm): {sel.sum()} of {len(rows)}")
print_parts(prior, ep, sel, [("near-still", still), ("lift", lift), ("other", ~still & ~lift)])
if sel.any():
    print("  finger opening there (0, 10, 50, 90, 100 %): " + " ".join(f"{v:.4f}" for v in np.quantile(o[sel, ix["finger_opening"]], [0, 0.1, 0.5, 0.9, 1])))
    print("  mean action there: " + " ".join(f"{v:+.2f}" for v in a[sel].mean(0)))
widest = np.quantile(o[sel, ix["finger_opening"]], 0.9) if sel.any() else 0.0
for label, where in [(f"fingers still opening (< {widest - 0.001:.4f})", o[:, ix["finger_opening"]] < widest - 0.001),
                     (f"fingers fully open (>= {widest - 0.001:.4f})", o[:, ix["finger_opening"]] >= widest - 0.001)]:
    k = sel & where
    mean_z = a[k, 2].mean() if k.any() else float("nan")
    print(f"{label}: {k.sum()}, near-still {(k & still).sum()}, lift {(k & lift).sum()}, mean z command {mean_z:+.2f}")
names = [p["name"] for p in meta["policies"]]
gaps = []
for e in np.flatnonzero(prior["episode_policy"] == names.index("move_obstruction")):
    acts = a[ep == e]  # the episode's training transitions, in order
    opens = np.flatnonzero(acts[:, 6] > 0.5)
    lifts = np.flatnonzero(acts[:, 2] > 0.5)
    lifts = lifts[lifts > opens[-1]] if len(opens) else lifts[:0]
    if len(lifts):
        gaps.append(int(lifts[0] - opens[-1]))
counts = np.bincount(gaps) if gaps else np.zeros(1, int)
print(f"bottle moves, steps from the last open command to the first lift after it ({len(gaps)} episodes): " + ", ".join(f"{k}: {c}" for k, c in enumerate(counts) if c))
