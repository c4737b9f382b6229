"""Shared by the dataset analysis scripts (`start_actions.py`, `skill_ends.py`, `gap_actions.py`,
`bottle_ends.py`): a dataset's metadata, the rows of its training transitions (each episode up to
its script's end, as `run-experiment` trains on the prior), and the scale COG's inputs are
standardised by."""
import json

import numpy as np


def metadata(d):
    """The dataset's metadata as a dict (stored as a JSON byte string)."""
    m = d["metadata"]
    return json.loads(bytes(m).decode()) if m.dtype.kind in "uS" else m.item()


def training_rows(d):
    """(rows, episode, step): each training transition's row, its episode and its step in it."""
    lens = d["episode_lengths"]
    rows = np.concatenate([np.arange(a, a + n) for a, n in zip(d["episode_starts"], lens)])
    return rows, np.repeat(np.arange(len(lens)), lens), np.concatenate([np.arange(n) for n in lens])


def input_sd(prior, task):
    """Per observation dimension, the standard deviation of both datasets' transitions'
    observations, floored as ObsNorm floors it (src/learn/nets.rs): the scale COG's state inputs
    are standardised by."""
    obs = np.concatenate([prior["observations"][prior["obs_index"]], task["observations"][task["obs_index"]]])
    return np.maximum(obs.std(0), 1e-2)
