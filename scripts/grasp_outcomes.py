#!/usr/bin/env python3
"""Per episode of a recorded rollout (`cog rollout ... --out DIR`): when the gripper was first
commanded to close, for how many steps the target was grasped, how high it got, whether the task
succeeded, the policy's mean translation command after the grasp was lost, and (drawer) where
the end-effector was relative to the target when it closed (cm). Where the target was grasped,
"closed" is the first step of the run of close commands that led to the first grasp (a close
earlier in the episode, such as blocked 1's push of the top drawer with the gripper shut, is not
the grasp's); otherwise the first close command. Last, for the drawer, the mean offset at that
close over the episodes that grasped the target, split by whether they were solved at the end, with
their mean number of grasped steps, and where the target was (its y) at the first grasped step.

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
    offsets = {}
    target_y = []
    print("episode  success  close_step  grasped_steps  max_height_m  mean_|a|_after_loss  ee-target_at_close_cm")
    for ep in episodes:
        rows = list(csv.DictReader(open(root / f"episode_{int(ep['episode']):03d}" / "steps.csv")))
        close = next((int(r["t"]) for r in rows if float(r["a6"]) < CLOSE), None)
        grasped = [int(r["t"]) for r in rows if float(r["target_grasped"]) > 0]
        if grasped:
            # rows[t - 1] is step t: from the first grasped step back to the nearest close
            # command, then back to the first step of that run of closes
            a6 = lambda t: float(rows[t - 1]["a6"])
            t = grasped[0]
            while t > 1 and a6(t) >= CLOSE:
                t -= 1
            while t > 1 and a6(t - 1) < CLOSE:
                t -= 1
            if a6(t) < CLOSE:
                close = t
        height = max(float(r["target_height"]) for r in rows)
        after = ""
        if close is not None and grasped and grasped[-1] < int(rows[-1]["t"]):
            lost = [r for r in rows if int(r["t"]) > grasped[-1]]
            mags = [sum(float(r[f"a{i}"]) ** 2 for i in range(3)) ** 0.5 for r in lost]
            after = f"{sum(mags) / len(mags):.3f}"
        offset = ""
        if close is not None and "s_target_x" in rows[0]:
            r = rows[close - 1]
            d = [100 * (float(r['s_ee_' + k]) - float(r['s_target_' + k])) for k in "xyz"]
            if grasped:
                offsets.setdefault(ep["success_at_end"] == "1", []).append((d, len(grasped)))
                target_y.append(float(rows[grasped[0] - 1]["s_target_y"]))
            offset = " ".join(f"{v:+.1f}" for v in d)
        print(f"{ep['episode']:>7}  {ep['success_at_end']:>7}  {str(close):>10}  {len(grasped):>13}  {height:>12.3f}  {after:>19}  {offset:>21}")
    for solved, label in ((True, "grasped, solved"), (False, "grasped, not solved")):
        if offsets.get(solved):
            ds = offsets[solved]
            mean = " ".join(f"{sum(d[i] for d, _ in ds) / len(ds):+.1f}" for i in range(3))
            held = sum(n for _, n in ds) / len(ds)
            print(f"{label}: {len(ds)} episodes, mean end-effector - target at the close (x y z, cm) {mean}, grasped for {held:.1f} steps")
    if target_y:
        print(f"target y at the first grasped step: mean {sum(target_y) / len(target_y):.4f} m, range {min(target_y):.4f}-{max(target_y):.4f} ({len(target_y)} episodes)")


if __name__ == "__main__":
    main(sys.argv[1])
