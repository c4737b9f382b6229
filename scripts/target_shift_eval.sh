#!/usr/bin/env bash
# Final policies of a drawer run evaluated from the open drawer with the target moved along the
# drawer's axis: for each y, a copy of mjcf/ whose drawer.xml sets target_object_in_drawer's y
# (0.055 in the repository; smaller is further forward, towards the robot), read through
# COG_MJCF_DIR, then `cog eval` (250 trials, seed 0) of each cell's policy.pt.
#
#   scripts/target_shift_eval.sh RUN_DIR CELL... (e.g. runs/drawer_v13_blocked1_only cog-s0 bc_all-s0)
#
# YS overrides the list of y values; COG names the cog binary (default: cog on PATH).
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 RUN_DIR CELL..." >&2; exit 2; }
run=$1; shift
cog=${COG:-cog}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
line='<numeric name="target_object_in_drawer" data="0 0.055 0.0275"/>'
grep -qF "$line" "$root/mjcf/drawer.xml" || { echo "$root/mjcf/drawer.xml: target_object_in_drawer is not '$line'" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for y in ${YS:-0.055 0.051 0.047 0.043}; do
    d="$tmp/y$y"
    cp -r "$root/mjcf" "$d"
    sed -i "s|$line|${line/0.055/$y}|" "$d/drawer.xml"
    for cell in "$@"; do
        [ -f "$run/cells/$cell/policy.pt" ] || { echo "$run/cells/$cell/policy.pt: no such policy (is the cell finished?)" >&2; exit 1; }
        out=$(COG_MJCF_DIR="$d" "$cog" eval --checkpoint "$run/cells/$cell/policy.pt" --task drawer --condition open_drawer 2>&1 | tail -1)
        echo "target y offset $y  $cell  ${out##*: }"
    done
done
