#!/usr/bin/env python3
"""Where pick-place's episodes fail, per episode of a recorded rollout (`cog rollout --task
pick_place ... --out DIR`): the outcome at the last step (solved; lifted, not placed: the object
5 cm or more above the table at some step; grasped, never lifted; never grasped), and for every
episode the first step at which the fingers close (opening below 3 cm) with the end-effector's
offset from the object one step before it — horizontal distance and height above the object —
so a close that came too high or beside the object shows. For the episodes not solved: the
end-effector's height, the finger opening, the gripper command (a6; the gripper closes below
-0.5) and the mean end-effector speed and translation command (a0-a2) over the last 10 steps (a
policy at rest commands nothing). Then a count by outcome. Reads DIR/episodes.csv and
DIR/episode_*/steps.csv (standard library only).

    python3 scripts/grasp_outcomes.py DIR
"""
import csv
import sys
from collections import Counter
from pathlib import Path


def f(row, key):
    return float(row[key])


def outcome(solved, rows):
    if solved:
        return "solved"
    # The object off the table by 5 cm counts as lifted whatever the contact flags say.
    if any(r["object_lifted"] == "1" or f(r, "s_object_z") > 0.05 for r in rows):
        return "lifted, not placed"
    if not any(r["object_grasped"] == "1" for r in rows):
        return "never grasped"
    return "grasped, never lifted"


def first_close(rows):
    k = next((j for j, r in enumerate(rows) if f(r, "s_finger_opening") < 0.03), None)
    if k is None:
        return "no close"
    r = rows[max(k - 1, 0)]
    dxy = ((f(r, "s_ee_x") - f(r, "s_object_x")) ** 2 + (f(r, "s_ee_y") - f(r, "s_object_y")) ** 2) ** 0.5
    dz = f(r, "s_ee_z") - f(r, "s_object_z")
    return f"closes at t {rows[k]['t']}, {dxy * 100:.1f} cm beside and {dz * 100:.1f} cm above the object"


def main(d):
    d = Path(d)
    counts = Counter()
    for e in csv.DictReader(open(d / "episodes.csv")):
        i = int(e["episode"])
        rows = list(csv.DictReader(open(d / f"episode_{i:03d}" / "steps.csv")))
        kind = outcome(e["success_at_end"] == "1", rows)
        counts[kind] += 1
        line = f"episode {i}: {kind}; {first_close(rows)}"
        if kind != "solved":
            tail = rows[-10:]
            step = lambda a, b: sum((f(a, k) - f(b, k)) ** 2 for k in ("s_ee_x", "s_ee_y", "s_ee_z")) ** 0.5
            speed = sum(step(a, b) for a, b in zip(tail[1:], tail)) / max(len(tail) - 1, 1)
            cmd = sum(sum(f(r, f"a{k}") ** 2 for k in range(3)) ** 0.5 for r in tail) / len(tail)
            last = rows[-1]
            line += (
                f"; ends with the end-effector at z {f(last, 's_ee_z'):.3f} m, fingers {f(last, 's_finger_opening') * 100:.1f} cm apart, "
                f"gripper command {f(last, 'a6'):+.2f}, speed {speed:.4f} m/step, translation command {cmd:.2f}"
            )
        print(line)
    print("by outcome:", dict(counts))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
