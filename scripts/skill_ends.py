#!/usr/bin/env python3
"""How far the prior data's skill ends are from the task data's starts, per state dimension, in
standard deviations of both datasets' observations (the scale the learners' inputs are
standardised by): Q-learning can only stitch a skill to the task if the skill ends where the task
starts. Per prior policy whose episodes end in the task's start situation (by default the
drawer's two opening skills), over its successful episodes' last states (`episode_lengths`).

    PYTHONPATH=.deps/numpy python3 scripts/skill_ends.py runs/drawer_state/data/prior-*.npz runs/drawer_state/data/task-*.npz [POLICY ...]
"""
import json
import sys

import numpy as np

prior, task = np.load(sys.argv[1]), np.load(sys.argv[2])
meta = json.loads(bytes(prior["metadata"]).decode()) if prior["metadata"].dtype.kind in "uS" else prior["metadata"].item()
names = [p["name"] for p in meta["policies"]]
wanted = sys.argv[3:] or ["drawer_open", "close_top_open_bottom"]
obs = np.concatenate([prior["observations"][prior["obs_index"]], task["observations"][task["obs_index"]]])
sd = np.maximum(obs.std(0), 1e-2)  # ObsNorm's floor (src/learn/nets.rs)
starts = task["observations"][task["obs_index"][task["episode_starts"]]]
ok = prior["episode_success"].astype(bool)
for name in wanted:
    sel = ok & (prior["episode_policy"] == names.index(name))
    last = (prior["episode_starts"] + prior["episode_lengths"] - 1)[sel]
    ends = prior["observations"][prior["next_obs_index"][last]]
    d = (ends.mean(0) - starts.mean(0)) / sd
    k = int(np.abs(d).argmax())
    print(f"{name}: {sel.sum()} successful episodes; mean end - mean task start, largest {d[k]:+.3f} sd at dimension {k}")
    print("  " + " ".join(f"{v:+.3f}" for v in d))
