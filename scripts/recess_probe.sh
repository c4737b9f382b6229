#!/bin/bash
# The drawer's trained policies in the committed scene and in a copy whose top drawer sits RECESS
# metres further into the cabinet (mjcf/drawer.xml's top_drawer body, pos y -0.1 -> -0.1 + RECESS),
# paired: the same policy, condition, trials and episode seeds (`cog eval --seed`). Over the bottom
# drawer's hook point the gripper's servo body reaches to the closed top drawer's front face (ee y
# + 0.020 against the face at y 0.145 with the hook at 0.125), so a descent a few millimetres past
# the hook rests on that front's top edge (`cog contacts`); the recessed copy moves the face back.
# Nothing in the repo is changed: the copy lives in a temporary folder, read through COG_MJCF_DIR.
#
#   bash scripts/recess_probe.sh RUN_DIR [RECESS] [TRIALS] [SEED] [CELL ...]
#   bash scripts/recess_probe.sh --scene OUT_DIR [RECESS]
#
# RUN_DIR holds cells/<cell>/policy.pt (a run-experiment output); RECESS 0.008, TRIALS 250 and
# SEED 7 by default; CELL every cog-s* and bc_oracle-s* cell of RUN_DIR by default. Needs the
# release binary (cargo build --release). Prints one line per cell and condition: successes in
# the committed scene, then in the recessed copy. With --scene it only writes the recessed copy
# of mjcf/ to OUT_DIR (for `COG_MJCF_DIR=OUT_DIR cog rollout ...`) and exits.
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: bash scripts/recess_probe.sh RUN_DIR [RECESS] [TRIALS] [SEED] [CELL ...] | --scene OUT_DIR [RECESS]"

# recessed_scene OUT_DIR RECESS: mjcf/ copied to OUT_DIR with the top drawer RECESS m further in.
recessed_scene() {
  local y old
  y=$(python3 -c "print(round(-0.1 + $2, 6))")
  old='<body name="top_drawer" childclass="drawer" pos="0 -0.1 0.075">'
  grep -qF "$old" mjcf/drawer.xml || { echo "mjcf/drawer.xml: top_drawer body not at pos=\"0 -0.1 0.075\"" >&2; exit 2; }
  mkdir -p "$1" && cp -r mjcf/. "$1"
  sed -i "s|$old|<body name=\"top_drawer\" childclass=\"drawer\" pos=\"0 $y 0.075\">|" "$1/drawer.xml"
  echo "$y"
}

if [ "${1:-}" = --scene ]; then
  out=${2:?$usage}
  y=$(recessed_scene "$out" "${3:-0.008}")
  echo "$out: mjcf/ with the top drawer body at y $y"
  exit 0
fi
run=${1:?$usage}
recess=${2:-0.008}; trials=${3:-250}; seed=${4:-7}; shift $(( $# < 4 ? $# : 4 ))
conditions=(open_drawer closed_drawer blocked_top_open blocked_obstacle)
cells=("$@")
if [ ${#cells[@]} -eq 0 ]; then
  for d in "$run"/cells/cog-s* "$run"/cells/bc_oracle-s*; do [ -f "$d/policy.pt" ] && cells+=("$(basename "$d")"); done
fi
[ ${#cells[@]} -gt 0 ] || { echo "no cells with a policy.pt under $run/cells" >&2; exit 2; }
bin=target/release/cog
[ -x $bin ] || { echo "$bin missing: run cargo build --release first" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
y=$(recessed_scene "$tmp/mjcf" "$recess")
one() { # cell condition scene
  if [ "$3" = recessed ]; then export COG_MJCF_DIR="$tmp/mjcf"; else unset COG_MJCF_DIR; fi
  $bin eval --checkpoint "$run/cells/$1/policy.pt" --task drawer --condition "$2" --trials "$trials" --seed "$seed" \
    | sed -n 's/.*(\([0-9]*\)\/.*/\1/p' > "$tmp/$1.$2.$3"
}
export -f one; export bin run trials seed tmp
for c in "${cells[@]}"; do for k in "${conditions[@]}"; do
  for s in committed recessed; do echo "$c $k $s"; done; done; done | xargs -P 2 -L 1 bash -c 'one $0 $1 $2'
echo "top drawer recessed $recess m (body y $y); $trials trials per cell and condition, seed $seed; successes committed -> recessed"
for c in "${cells[@]}"; do
  line="$c:"
  for k in "${conditions[@]}"; do
    line="$line  $k $(cat "$tmp/$c.$k.committed") -> $(cat "$tmp/$c.$k.recessed")"
  done
  echo "$line"
done
