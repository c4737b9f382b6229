#!/usr/bin/env python3
"""Where the drawer prior's bottle moves leave the bottle: for the `move_obstruction` episodes of a
prior dataset, the bottle's position right after the script's end, against the starts of the
openings from the closed drawer (`drawer_open` episodes), whose bottle stands in the parked box
(`obstruction_parked_low/high` in mjcf/drawer.xml). A bottle move links to an opening only if it
leaves the bottle where the openings start: standing (z within 3 mm of its upright height) in that
box (within 1 cm of it). Also the standardised distance from each move's end to the nearest
opening's start, against that between openings' starts, in the scale COG's inputs are
standardised by (both datasets' observations).

    PYTHONPATH=.deps/numpy python3 scripts/bottle_ends.py runs/drawer_state/data/prior-*.npz runs/drawer_state/data/task-*.npz
"""
import os
import re
import sys

import numpy as np

from prior_rows import input_sd, metadata

prior, task = np.load(sys.argv[1]), np.load(sys.argv[2])
meta = metadata(prior)
names, conds, layout = [p["name"] for p in meta["policies"]], meta["conditions"], meta["observation_layout"]
sd = input_sd(prior, task)
bottle = [layout.index(n) for n in ("obstruction_x", "obstruction_y", "obstruction_z")]


def ends(policy, ok):
    sel = (prior["episode_policy"] == names.index(policy)) & (prior["episode_success"].astype(bool) == ok)
    last = (prior["episode_starts"] + prior["episode_lengths"] - 1)[sel]
    return prior["observations"][prior["next_obs_index"][last]]


starts = None
if "drawer_open" in names:
    sel = (prior["episode_policy"] == names.index("drawer_open")) & (prior["episode_condition"] == conds.index("closed_drawer"))
    starts = prior["observations"][prior["obs_index"][prior["episode_starts"][sel]]]
scene = open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "mjcf", "drawer.xml")).read()


def numeric(name):
    return np.array([float(v) for v in re.search(f'<numeric name="{name}" data="([^"]*)"', scene).group(1).split()])


lo, hi = numeric("obstruction_parked_low"), numeric("obstruction_parked_high")
upright_z = numeric("obstruction_blocking")[2]  # the set-ups stand the bottle at this height
for ok in (True, False):
    e = ends("move_obstruction", ok)
    if len(e) == 0:
        continue
    b = e[:, bottle]
    upright = np.abs(b[:, 2] - upright_z) < 0.003
    inbox = np.all((b[:, :2] >= lo - 0.01) & (b[:, :2] <= hi + 0.01), axis=1)
    print(f"move_obstruction, script {'succeeded' if ok else 'failed'}: {len(e)} episodes; bottle upright {upright.sum()}, in the parked box {inbox.sum()}, both {(upright & inbox).sum()} ({(upright & inbox).mean():.0%}); off the table (|x| or |y| > 0.6) {(np.abs(b[:, :2]) > 0.6).any(1).sum()}")
    print("  bottle z quantiles (0, 10, 50, 90, 100 %): " + " ".join(f"{v:.3f}" for v in np.percentile(b[:, 2], [0, 10, 50, 90, 100])))
    if ok and starts is not None and len(starts) > 1:
        E, S = e / sd, starts / sd
        nn = np.array([np.linalg.norm(S - x, axis=1).min() for x in E])
        ss = np.array([np.sort(np.linalg.norm(S - x, axis=1))[1] for x in S[:500]])
        print(f"  standardised distance to the nearest opening's start: median {np.median(nn):.2f}, 90 % {np.percentile(nn, 90):.2f} (openings' starts to each other: median {np.median(ss):.2f})")
