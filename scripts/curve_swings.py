#!/usr/bin/env python3
"""How a method's 10-episode evaluations swing late in training, and whether the novel drawer
conditions swing with the training condition: per cell, each condition's evaluations from step
FROM on; pooled over the cells, the correlation of the open-drawer rate with the closed-drawer,
blocked-1 and blocked-2 rates, and the closed-drawer rate when the open-drawer rate is low or high.

    python3 scripts/curve_swings.py [--method cog] [--from 40000] results/table1-state/drawer_v9_cog_bc/results.json ...

Standard library only.
"""
import argparse
import json
import math

CONDS = ["open_drawer", "closed_drawer", "blocked_top_open", "blocked_obstacle"]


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
    pooled = {c: [] for c in CONDS}
    for path in args.results:
        cells = [c for c in json.load(open(path))["cells"] if c["method"] == args.method]
        for c in cells:
            pts = [p for p in c["curve"] if p["step"] >= args.start]
            print(f"{path} {args.method}-s{c['seed']}")
            # A run evaluated from some of the conditions only ([eval] conditions) has only those.
            for cond in [k for k in CONDS if pts and k in pts[0]["success"]]:
                v = [p["success"][cond] for p in pts]
                pooled[cond] += v
                print(f"  {cond:<17} mean {sum(v) / len(v):.2f}  [{' '.join(f'{x:.1f}' for x in v)}]")
    o, cl, b1, b2 = (pooled[c] for c in CONDS)
    print(f"pooled: {len(o)} evaluations from step {args.start}")
    pairs = [(name, v) for name, v in [("closed", cl), ("blocked 1", b1), ("blocked 2", b2)] if len(v) == len(o)]
    corrs = [f"corr(open, {n}) {corr(o, v):.2f}" for n, v in pairs]
    if len(cl) == len(b1) == len(o):
        corrs.append(f"corr(closed, blocked 1) {corr(cl, b1):.2f}")
    print("  " + "   ".join(corrs))
    for name, keep in [("open < 0.5", lambda x: x < 0.5), ("open >= 0.8", lambda x: x >= 0.8)]:
        sel = [i for i, x in enumerate(o) if keep(x)]
        if sel:
            means = ", ".join(f"{n} mean {sum(v[i] for i in sel) / len(sel):.2f}" for n, v in pairs)
            print(f"  when {name:<11} (n {len(sel):>2}): {means}")


if __name__ == "__main__":
    main()
