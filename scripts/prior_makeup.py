#!/usr/bin/env python3
"""A dataset's make-up: episodes per policy and initial condition, each with the share that met
the policy's own goal (`episode_success`). Read down a condition's column to see what the data
does from that start: with `starts = "own"` (the paper's data) each prior skill starts only from
the condition it undoes, with `starts = "any"` from all of them (results/README.md, session 13).

    PYTHONPATH=.deps/numpy python3 scripts/prior_makeup.py DATASET.npz
"""
import sys

import numpy as np

from prior_rows import metadata

d = np.load(sys.argv[1])
meta = metadata(d)
policies, conditions = [p["name"] for p in meta["policies"]], meta["conditions"]
ep, ec, ok = d["episode_policy"], d["episode_condition"], d["episode_success"]
print("policy \\ start".ljust(24) + "".join(c.rjust(19) for c in conditions))
for i, name in enumerate(policies):
    cells = []
    for j in range(len(conditions)):
        k = (ep == i) & (ec == j)
        cells.append(f"{k.sum():5d} ({ok[k].mean() if k.any() else 0:4.0%} ok)".rjust(19))
    print(name.ljust(24) + "".join(cells))
print("episodes".ljust(24) + "".join(f"{(ec == j).sum():5d}".rjust(19) for j in range(len(conditions))))
