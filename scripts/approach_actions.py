#!/usr/bin/env python3
"""What the drawer's scripted task data command in y on the way to the target (`take_target`),
by where the end-effector is: over the transitions of a task dataset with the fingers open and
the end-effector within 2 cm of the target's centre in x, the mean and 10th/90th percentiles of
the y command a1 (one unit moves the end-effector's target 3 cm, `TRANSLATION_SCALE`) in bins of the end-effector's offset
from the target's centre in y, once for the approach high above it (5-9 cm above the centre)
and once for the descent (1-5 cm above). What a learned policy's approach and correction can be
compared with (`scripts/policy_grasps.py`). Standard library only.

    python3 scripts/approach_actions.py runs/NAME/data/task-*.npz
"""
import statistics as st
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from task_grasps import pct, transitions  # noqa: E402

BINS = [(-0.03, -0.015), (-0.015, -0.005), (-0.005, 0.005), (0.005, 0.015), (0.015, 0.03)]
BANDS = [("approach, 5-9 cm above", 0.05, 0.09), ("descent, 1-5 cm above", 0.01, 0.05)]


def main(path):
    _, layout, width, obs, adim, act, obs_index = transitions(path)
    col = {k: layout.index(k) for k in ("ee_x", "ee_y", "ee_z", "target_x", "target_y", "target_z", "gripper_open")}
    cells = {(b, k): [] for b in range(len(BANDS)) for k in range(len(BINS))}
    for t, i in enumerate(obs_index):
        o = obs[i * width:(i + 1) * width]
        dx, dy, dz = (o[col["ee_" + a]] - o[col["target_" + a]] for a in "xyz")
        if o[col["gripper_open"]] < 0.5 or abs(dx) > 0.02:
            continue
        for b, (_, lo, hi) in enumerate(BANDS):
            if lo <= dz < hi:
                for k, (ylo, yhi) in enumerate(BINS):
                    if ylo <= dy < yhi:
                        cells[(b, k)].append(act[t * adim + 1])
    print(f"{path}: the y command a1 with the fingers open, within 2 cm of the target in x")
    for b, (name, _, _) in enumerate(BANDS):
        print(f"  {name}:")
        for k, (ylo, yhi) in enumerate(BINS):
            xs = cells[(b, k)]
            if not xs:
                print(f"    dy {ylo * 100:+.1f} to {yhi * 100:+.1f} cm: none")
                continue
            print(f"    dy {ylo * 100:+.1f} to {yhi * 100:+.1f} cm: n {len(xs):5d}  a1 mean {st.mean(xs):+.2f}"
                  f"  p10/90 {pct(xs, 0.1):+.2f} {pct(xs, 0.9):+.2f}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
