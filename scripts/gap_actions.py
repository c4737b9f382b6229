#!/usr/bin/env python3
"""What the drawer prior does with the bottom drawer closed and the end-effector down in its
handle's gap (y 0.11-0.14, z below 6 cm: where an opening hooks the bar and starts its pull):
the number of training transitions there (each episode up to its script's end) per prior skill,
their mean y and z actions, and how many are near-still (translation command shorter than 0.3).
A unimodal policy fitted to them commands about their average there. Then, per skill, the same
transitions split by whether their episode met the skill's goal (`episode_success`, what BC
oracle's filter keeps), with their mean y action and the share that pull (y below -0.2) and push (above 0.2). Last, the
same for the hooked stroke on its way (ee below 6 cm, bottom drawer opened 0.02-0.95), by how
far open the drawer is: what a policy fitted to the successful or to all episodes commands while
it drags the drawer.

    PYTHONPATH=.deps/numpy python3 scripts/gap_actions.py runs/drawer_state_v9_gamma99_alpha5/data/prior-*.npz
"""
import sys

import numpy as np

from prior_rows import metadata, training_rows

prior = np.load(sys.argv[1])
meta = metadata(prior)
names = [p["name"] for p in meta["policies"]]
layout = meta["observation_layout"]
bottom = layout.index("bottom_drawer_open_fraction")
rows, ep, _ = training_rows(prior)
o, a = prior["observations"][prior["obs_index"][rows]], prior["actions"][rows]
sel = (o[:, bottom] < 0.02) & (o[:, 2] < 0.06) & (o[:, 1] > 0.11) & (o[:, 1] < 0.14)
print(f"transitions with the bottom drawer closed and the ee in its handle's gap (y 0.11-0.14, z < 0.06): {sel.sum()}")
pol = prior["episode_policy"][ep]
for i, n in enumerate(names):
    k = sel & (pol == i)
    if k.sum():
        still = (np.linalg.norm(a[k, 0:3], axis=1) < 0.3).sum()
        print(f"  {n}: {k.sum()}, mean action y {a[k,1].mean():+.2f}, z {a[k,2].mean():+.2f}, near-still {still}")
print("by the episode's outcome (BC oracle keeps the successful ones):")
ok = prior["episode_success"][ep].astype(bool)
for i, n in enumerate(names):
    for label, out in [("successful", ok), ("failed", ~ok)]:
        k = sel & (pol == i) & out
        if k.sum():
            print(f"  {n}, {label}: {k.sum()} in {len(np.unique(ep[k]))} episodes, mean action y {a[k,1].mean():+.2f}, pull {(a[k,1] < -0.2).mean():.0%}, push {(a[k,1] > 0.2).mean():.0%}")
print("while the bottom drawer opens (ee z < 0.06), all skills, by the episode's outcome:")
for lo, hi in [(0.02, 0.3), (0.3, 0.6), (0.6, 0.95)]:
    k0 = (o[:, bottom] >= lo) & (o[:, bottom] < hi) & (o[:, 2] < 0.06)
    for label, out in [("successful", ok), ("failed", ~ok)]:
        k = k0 & out
        if k.sum():
            print(f"  opened {lo:.2f}-{hi:.2f}, {label}: {k.sum()}, mean action y {a[k,1].mean():+.2f}, pull {(a[k,1] < -0.2).mean():.0%}, push {(a[k,1] > 0.2).mean():.0%}")
