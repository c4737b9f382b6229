"""Shared by the dataset analysis scripts (`start_actions.py`, `skill_ends.py`, `gap_actions.py`):
a dataset's metadata, and the rows of its training transitions (each episode up to its script's
end, as `run-experiment` trains on the prior)."""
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
