#!/usr/bin/env python3
"""How a method's 10-episode evaluations swing late in training, and whether the novel conditions
swing with the training condition: per cell, each condition's evaluations from step FROM on; pooled
over the cells, the correlation of the training condition's rate (the open drawer; pick-place's
object in the gripper) with each novel condition's, and the novel conditions' means when the
training condition's rate is low or high.

    python3 scripts/curve_swings.py [--method cog] [--from 40000] results/table1-state/drawer_v9_cog_bc/results.json ...

Standard library only.
"""
import argparse
import json
import math

# Short names for the pooled lines; any other condition is named by its key.
SHORT = {"open_drawer": "open", "closed_drawer": "closed", "blocked_top_open": "blocked 1", "blocked_obstacle": "blocked 2",
         "object_in_gripper": "gripper", "object_on_table": "table"}


def corr(a, b):
    ma, mb = sum(a) / len(a), sum(b) / len(b)
    cov = sum((x - ma) * (y - mb) for x, y in zip(a, b))
    va, vb = sum((x - ma) ** 2 for x in a), sum((y - mb) ** 2 for y in b)
    return cov / math.sqrt(va * vb) if va > 0 and vb > 0 else float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--method", default="cog")
    ap.add_argument("--from", dest="start", type=int, default=40000)
    ap.add_argument("results", nargs="+")
    args = ap.parse_args()
    pooled = {}
    for path in args.results:
        res = json.load(open(path))
        cells = [c for c in res["cells"] if c["method"] == args.method]
        for c in cells:
            pts = [p for p in c["curve"] if p["step"] >= args.start]
            print(f"{path} {args.method}-s{c['seed']}")
            # A run evaluated from some of the conditions only ([eval] conditions) has only those.
            for cond in [k for k in res["conditions"] if pts and k in pts[0]["success"]]:
                v = [p["success"][cond] for p in pts]
                pooled.setdefault(cond, []).extend(v)
                print(f"  {cond:<17} mean {sum(v) / len(v):.2f}  [{' '.join(f'{x:.1f}' for x in v)}]")
    if not pooled:
        raise SystemExit(f"no evaluations from step {args.start} on for method {args.method}")
    # The training condition is the first (results.json lists it first, as the report reads it).
    train, *novel = pooled
    o, tname = pooled[train], SHORT.get(train, train)
    print(f"pooled: {len(o)} evaluations from step {args.start}")
    pairs = [(SHORT.get(k, k), pooled[k]) for k in novel if len(pooled[k]) == len(o)]
    corrs = [f"corr({tname}, {n}) {corr(o, v):.2f}" for n, v in pairs]
    cl, b1 = pooled.get("closed_drawer"), pooled.get("blocked_top_open")
    if cl is not None and b1 is not None and len(cl) == len(b1) == len(o):
        corrs.append(f"corr(closed, blocked 1) {corr(cl, b1):.2f}")
    print("  " + "   ".join(corrs))
    for name, keep in [(f"{tname} < 0.5", lambda x: x < 0.5), (f"{tname} >= 0.8", lambda x: x >= 0.8)]:
        sel = [i for i, x in enumerate(o) if keep(x)]
        if sel:
            means = ", ".join(f"{n} mean {sum(v[i] for i in sel) / len(sel):.2f}" for n, v in pairs)
            print(f"  when {name:<11} (n {len(sel):>2}): {means}")


if __name__ == "__main__":
    main()
