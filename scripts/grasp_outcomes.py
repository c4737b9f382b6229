#!/usr/bin/env python3
"""Per episode of a recorded rollout (`cog rollout ... --out DIR`): when the gripper was first
commanded to close, for how many steps the target was grasped, how high it got, whether the task
succeeded, the policy's mean translation command after the grasp was lost, and (drawer) where
the end-effector was relative to the target when it closed (cm).

    python3 scripts/grasp_outcomes.py DIR

Reads DIR/episodes.csv and DIR/episode_*/steps.csv (standard library only).
"""
import csv
import sys
from pathlib import Path

CLOSE = -0.3  # gripper command (a6) below this: "close"


def main(root):
    root = Path(root)
    episodes = list(csv.DictReader(open(root / "episodes.csv")))
    print("episode  success  close_step  grasped_steps  max_height_m  mean_|a|_after_loss  ee-target_at_close_cm")
    for ep in episodes:
        rows = list(csv.DictReader(open(root / f"episode_{int(ep['episode']):03d}" / "steps.csv")))
        close = next((int(r["t"]) for r in rows if float(r["a6"]) < CLOSE), None)
        grasped = [int(r["t"]) for r in rows if float(r["target_grasped"]) > 0]
        height = max(float(r["target_height"]) for r in rows)
        after = ""
        if close is not None and grasped and grasped[-1] < int(rows[-1]["t"]):
            lost = [r for r in rows if int(r["t"]) > grasped[-1]]
            mags = [sum(float(r[f"a{i}"]) ** 2 for i in range(3)) ** 0.5 for r in lost]
            after = f"{sum(mags) / len(mags):.3f}"
        offset = ""
        if close is not None and "s_target_x" in rows[0]:
            r = rows[close - 1]
            offset = " ".join(f"{100 * (float(r['s_ee_' + k]) - float(r['s_target_' + k])):+.1f}" for k in "xyz")
        print(f"{ep['episode']:>7}  {ep['success_at_end']:>7}  {str(close):>10}  {len(grasped):>13}  {height:>12.3f}  {after:>19}  {offset:>21}")


if __name__ == "__main__":
    main(sys.argv[1])
