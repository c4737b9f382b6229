#!/usr/bin/env python3
"""Whether a drawer rollout's stalls after the bottle are a release that never comes (`cog rollout
--task drawer --condition blocked_obstacle ... --out DIR`). For each episode that cleared the bottle
from the drawer's front and never opened the bottom drawer: at its last step, whether the gripper is
closed with the end-effector at the bottle (within 5 cm of its axis horizontally, below 9 cm), whether the
bottle still counts as grasped, the bottle's height (about 0.05 m standing, 0.03 m on its side), and
the mean gripper command a6 over the last 20 steps (the latch opens above +0.5). Then the counts.
Reads DIR/episode_*/steps.csv (standard library only; the milestone test and the distance are
scripts/chain_outcomes.py's).

    python3 scripts/stall_release.py DIR [DIR ...]
"""
import csv
import sys
from pathlib import Path

from chain_outcomes import first, xy_distance


def main(dirs):
    total = at_bottle = held = 0
    for d in dirs:
        for f in sorted(Path(d).glob("episode_*/steps.csv")):
            rows = list(csv.DictReader(open(f)))
            if first(rows, "obstruction_cleared") is None or first(rows, "bottom_drawer_opened") is not None:
                continue
            last = rows[-1]
            closed = float(last["s_gripper_open"]) < 0.5
            near = xy_distance(last, "obstruction") < 0.05 and float(last["s_ee_z"]) < 0.09
            grasped = float(last["obstruction_grasped"]) > 0.5
            a6 = sum(float(r["a6"]) for r in rows[-20:]) / len(rows[-20:])
            total += 1
            at_bottle += closed and near
            held += grasped
            print(f"{d}/{f.parent.name}: closed at the bottle {int(closed and near)}, bottle grasped {int(grasped)}, "
                  f"bottle z {float(last['s_obstruction_z']):.3f}, end-effector z {float(last['s_ee_z']):.3f}, "
                  f"gripper command over the last 20 steps {a6:+.2f}")
    print(f"{total} episodes cleared the bottle and never opened the drawer; at the end {at_bottle} closed at the bottle, "
          f"{held} with the bottle still grasped")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit("usage: stall_release.py DIR [DIR ...]  (folders written by `cog rollout --out DIR`)")
    main(sys.argv[1:])
