"""Shared by the dataset analysis scripts (`start_actions.py`, `squeeze_actions.py`,
`skill_ends.py`, `gap_actions.py`, `bottle_ends.py`): a dataset's metadata, the rows of its
training transitions (each episode up to its script's end, as `run-experiment` trains on the
prior), the scale COG's inputs are standardised by, and a selection's split by action and skill."""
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


def print_parts(prior, ep, sel, parts):
    """For each (label, mask) of `parts`: how many of the selected training transitions `sel` it
    holds, their share, and their count per prior skill (`ep`: each row's episode)."""
    names = [p["name"] for p in metadata(prior)["policies"]]
    for label, part in parts:
        k = sel & part
        by = np.bincount(prior["episode_policy"][ep[k]], minlength=len(names))
        print(f"  {label}: {k.sum()} ({k.sum() / max(sel.sum(), 1):.0%}): " + ", ".join(f"{names[i]} {c}" for i, c in enumerate(by) if c))
