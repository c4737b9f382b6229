#!/usr/bin/env python3
"""Where a drawer rollout's fingers meet the bottom drawer's handle, and where the target then lies
at the grasp (`cog rollout --task drawer ... --out DIR`, any condition that opens the bottom drawer).

For each episode that opens the bottom drawer: the end-effector's y at the first step the drawer
has moved (open fraction > 0.02: the hook), the drawer's open fraction and the target's y one step
before the target is first grasped (or 10 steps after the opening if it never is), and the
end-effector's y offset from the target there. Prints the means (and the hook's standard
deviation), the offset split by whether the episode was solved at its last step. Read beside
`scripts/recess_probe.sh`: the closed top drawer's front, just past the hook point, guides a
descent that aims past it. Reads DIR/episode_*/steps.csv (standard library only).

    python3 scripts/hook_offsets.py DIR [DIR ...]
"""
import csv
import statistics as st
import sys
from pathlib import Path


def mean(xs):
    return st.mean(xs) if xs else float("nan")


def main(dirs):
    for d in dirs:
        hooks, fracs, target_y, offsets = [], [], [], {True: [], False: []}
        for f in sorted(Path(d).glob("episode_*/steps.csv")):
            rows = list(csv.DictReader(open(f)))
            opened = [i for i, r in enumerate(rows) if float(r["bottom_drawer_opened"]) > 0.5]
            if not opened:
                continue
            moved = next(i for i, r in enumerate(rows) if float(r["bottom_drawer_open_fraction"]) > 0.02)
            hooks.append(float(rows[moved]["s_ee_y"]))
            grasped = [i for i, r in enumerate(rows) if float(r["target_grasped"]) > 0.5]
            i = grasped[0] - 1 if grasped else min(opened[0] + 10, len(rows) - 1)
            fracs.append(float(rows[i]["bottom_drawer_open_fraction"]))
            target_y.append(float(rows[i]["s_target_y"]))
            solved = float(rows[-1]["success"]) > 0.5
            offsets[solved].append(float(rows[i]["s_ee_y"]) - float(rows[i]["s_target_y"]))
        if not hooks:
            print(f"{d}: no episode opens the bottom drawer")
            continue
        print(
            f"{d}: {len(hooks)} episodes open the bottom drawer; ee y at the hook {mean(hooks):.4f} "
            f"(sd {st.pstdev(hooks):.4f}); at the grasp the drawer {mean(fracs):.3f} open, the target at "
            f"y {mean(target_y):.4f}, ee y - target y {mean(offsets[True]):+.4f} in the {len(offsets[True])} "
            f"solved, {mean(offsets[False]):+.4f} in the {len(offsets[False])} not"
        )


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
