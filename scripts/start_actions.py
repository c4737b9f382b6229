#!/usr/bin/env python3
"""What the drawer prior does beside the closed drawer's start: its training transitions (each
episode up to its script's end) with both drawers closed and the end-effector within 1 cm of the
task data's mean start position and within DEG degrees of its mean start orientation (default
180: position only), split by action — an episode's first step, a near-still step (translation
command shorter than 0.3, "neutral" not pressed), "neutral" pressed, a move — with each part's
count per prior skill. A unimodal policy fitted to all of them commands about their average there.

    PYTHONPATH=.deps/numpy python3 scripts/start_actions.py runs/drawer_state/data/prior-*.npz runs/drawer_state/data/task-*.npz [DEG]
"""
import sys

import numpy as np

from prior_rows import metadata, print_parts, training_rows

prior, task = np.load(sys.argv[1]), np.load(sys.argv[2])
deg = float(sys.argv[3]) if len(sys.argv) > 3 else 180.0
meta = metadata(prior)
layout = meta["observation_layout"]
bottom, top = layout.index("bottom_drawer_open_fraction"), layout.index("top_drawer_open_fraction")
starts = task["observations"][task["obs_index"][task["episode_starts"]]]
ee, q0 = starts[:, 0:3].mean(0), starts[:, 3:7].mean(0)
q0 /= np.linalg.norm(q0)
rows, ep, step = training_rows(prior)
o, a = prior["observations"][prior["obs_index"][rows]], prior["actions"][rows]
angle = np.degrees(2 * np.arccos(np.minimum(1.0, np.abs(o[:, 3:7] @ q0))))
sel = (np.linalg.norm(o[:, 0:3] - ee, axis=1) < 0.01) & (angle < deg) & (o[:, bottom] < 0.05) & (o[:, top] < 0.05)
move = np.linalg.norm(a[:, 0:3], axis=1)
print(f"prior transitions beside the closed drawer's start (1 cm, {deg:g} deg): {sel.sum()} of {len(rows)}")
print_parts(prior, ep, sel, [("first step of an episode", step == 0), ("near-still", (step > 0) & (move < 0.3) & (a[:, 7] < 0.5)),
                             ("neutral pressed", (step > 0) & (a[:, 7] >= 0.5)), ("a move", (step > 0) & (move >= 0.3) & (a[:, 7] < 0.5))])
