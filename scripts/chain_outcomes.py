#!/usr/bin/env python3
"""Where the drawer's skill chain stops, per episode of a recorded rollout (`cog rollout --task
drawer ... --out DIR`): the first step of each milestone (bottle grasped, bottle cleared from the
drawer's front, top drawer closed, bottom drawer opened, target grasped, task solved), and whether the
task was solved at the last step. Then a count of episodes by the last milestone they reached: read against a condition's chain (blocked 2: bottle grasped →
cleared → opened → target grasped → solved), it says which link fails.

    python3 scripts/chain_outcomes.py DIR

A stall is reported for the episodes that grasped the bottle and never cleared it, with the mean
end-effector speed over their last 20 steps (m per step). Last, the episodes not solved at the end,
grouped by the last milestone they reached: over their last 20 steps the mean end-effector speed
and the mean length of the translation command (a0-a2), and at the end the end-effector's height
and the gripper's state, and whether a distractor (an object only the prior's distractor skills
handle) was ever grasped and how far the end-effector ends from the nearest: a policy pressing
against something commands a long translation and does not move; one parked at rest commands
nothing; one that took up a distractor skill ends at a distractor. Reads DIR/episodes.csv and
DIR/episode_*/steps.csv (standard library only).
"""
import csv
import sys
from collections import Counter
from pathlib import Path

MILESTONES = [
    ("bottle_grasped", "obstruction_grasped"),
    ("bottle_cleared", "obstruction_cleared"),
    ("top_closed", "top_drawer_closed"),
    ("opened", "bottom_drawer_opened"),
    ("target_grasped", "target_grasped"),
    ("solved", "success"),
]


def first(rows, column):
    return next((int(r["t"]) for r in rows if float(r[column]) > 0.5), None)


def tail_speed(rows):
    """Mean end-effector speed over the episode's last 20 steps (m per step)."""
    tail = rows[-21:]
    d = [sum((float(b[f"s_ee_{k}"]) - float(a[f"s_ee_{k}"])) ** 2 for k in "xyz") ** 0.5 for a, b in zip(tail, tail[1:])]
    return sum(d) / max(len(d), 1)


def xy_distance(row, body):
    """Horizontal distance (m) from the end-effector to `body` (an observation prefix) in one step's row."""
    return ((float(row["s_ee_x"]) - float(row[f"s_{body}_x"])) ** 2 + (float(row["s_ee_y"]) - float(row[f"s_{body}_y"])) ** 2) ** 0.5


def main(root):
    root = Path(root)
    episodes = list(csv.DictReader(open(root / "episodes.csv")))
    print("episode  condition          " + "  ".join(f"{m:>14}" for m, _ in MILESTONES) + "  solved_at_end")
    last_reached = Counter()
    stalls = []
    unsolved = {}
    for ep in episodes:
        rows = list(csv.DictReader(open(root / f"episode_{int(ep['episode']):03d}" / "steps.csv")))
        steps = {m: first(rows, c) for m, c in MILESTONES}
        # A milestone that holds from the first step (the top drawer is closed from blocked 2's
        # start) says nothing about the policy: only those first reached after step 1 count.
        reached = [m for m, _ in MILESTONES if steps[m] is not None and steps[m] > 1]
        last_reached[reached[-1] if reached else "none"] += 1
        if steps["bottle_grasped"] is not None and steps["bottle_cleared"] is None:
            stalls.append((tail_speed(rows), float(rows[-1]["s_gripper_open"])))
        if float(rows[-1]["success"]) < 0.5:
            tail = rows[-21:][1:]  # the steps tail_speed measures
            command = sum(sum(float(r[f"a{i}"]) ** 2 for i in range(3)) ** 0.5 for r in tail) / max(len(tail), 1)
            grip = sum(float(r["a6"]) for r in tail) / max(len(tail), 1)
            end = rows[-1]
            to_bottle = xy_distance(end, "obstruction")
            to_distractor = min(xy_distance(end, f"distractor_{i}") for i in (0, 1))
            took_distractor = first(rows, "distractor_grasped") is not None
            group = reached[-1] if reached else "none"
            unsolved.setdefault(group, []).append((tail_speed(rows), command, float(end["s_ee_z"]), float(end["s_gripper_open"]), grip, to_bottle, to_distractor, took_distractor))
        cells = "  ".join(f"{str(steps[m]) if steps[m] is not None else '-':>14}" for m, _ in MILESTONES)
        print(f"{ep['episode']:>7}  {ep['condition']:<17}  {cells}  {ep['success_at_end']:>13}")
    print("\nlast milestone reached (after step 1): " + ", ".join(f"{m} {n}" for m, n in last_reached.most_common()))
    if stalls:
        speed = sum(s for s, _ in stalls) / len(stalls)
        closed = sum(1 for _, g in stalls if g < 0.5)
        print(f"grasped the bottle, never cleared it: {len(stalls)} episodes; end-effector speed over their last 20 steps {speed:.4f} m/step; gripper still closed at the end in {closed}")
    if unsolved:
        print("\nnot solved at the end, by last milestone: episodes, over the last 20 steps mean end-effector speed (m/step), command length |a0..a2| and gripper command a6 (the latch closes below −0.5), at the end mean end-effector height (m) and xy distance to the bottle's axis (m), and gripper open")
        for group, eps in sorted(unsolved.items(), key=lambda kv: -len(kv[1])):
            n = len(eps)
            mean = lambda i: sum(e[i] for e in eps) / n
            opened = sum(1 for e in eps if e[3] > 0.5)
            print(f"  {group:<15} {n:>4}  speed {mean(0):.4f}  command {mean(1):.2f}  gripper command {mean(4):+.2f}  height {mean(2):.3f}  to the bottle {mean(5):.3f}  gripper open in {opened}")
            took = sum(1 for e in eps if e[7])
            print(f"  {'':<15} {'':>4}  distractors: grasped one in {took}; at the end xy distance to the nearest {mean(6):.3f}")


if __name__ == "__main__":
    main(sys.argv[1])
