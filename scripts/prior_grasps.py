#!/usr/bin/env python3
"""How a pick-place prior's grasps end, per episode of a dataset (`cog collect --task pick_place
--kind prior ...` or a run's `data/prior-*.npz`), over each episode's recorded steps (to where its
script ended): how many times the gripper closes (a6 < -0.5; more than once only for
`grasp_retry`), whether both pads ever touch the cube (event `object_grasped`) and whether it is
ever lifted (`object_lifted`), whether the script succeeded, and how many episodes ran to the
episode's 40 steps before their script ended. Shows where scripted grasps fail (touched, then lost
as they lift) and how often `grasp_retry` retries (results/README.md, session 38).

    PYTHONPATH=.deps/numpy python3 scripts/prior_grasps.py DATASET.npz
"""
import sys
from collections import Counter

import numpy as np

d = np.load(sys.argv[1])
act, ev = d["actions"], d["events"]
starts, lengths, success = d["episode_starts"], d["episode_lengths"], d["episode_success"]
rows = Counter()
for s, n, ok in zip(starts, lengths, success):
    a, e = act[s:s + n], ev[s:s + n]
    closes = int((a[:, 6] < -0.5).sum())
    touched = "touched" if e[:, 0].max() > 0.5 else "never touched"
    lifted = "lifted" if e[:, 1].max() > 0.5 else "never lifted"
    rows[("succeeded" if ok else "failed", closes, touched, lifted)] += 1
print(f"{len(starts)} episodes, {int(success.sum())} succeeded; {int((lengths >= 40).sum())} ran to 40 steps before their script ended")
print("outcome | closes | cube touched by both pads | cube lifted | episodes")
for (ok, closes, touched, lifted), k in sorted(rows.items()):
    print(f"{ok} | {closes} | {touched} | {lifted} | {k}")
