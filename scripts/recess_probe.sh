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
#
# RUN_DIR holds cells/<cell>/policy.pt (a run-experiment output); RECESS 0.008, TRIALS 250 and
# SEED 7 by default; CELL every cog-s* and bc_oracle-s* cell of RUN_DIR by default. Needs the
# release binary (cargo build --release). Prints one line per cell and condition: successes in
# the committed scene, then in the recessed copy.
set -euo pipefail
cd "$(dirname "$0")/.."
run=${1:?usage: bash scripts/recess_probe.sh RUN_DIR [RECESS] [TRIALS] [SEED] [CELL ...]}
recess=${2:-0.008}; trials=${3:-250}; seed=${4:-7}; shift $(( $# < 4 ? $# : 4 ))
cells=("$@")
if [ ${#cells[@]} -eq 0 ]; then
  for d in "$run"/cells/cog-s* "$run"/cells/bc_oracle-s*; do [ -f "$d/policy.pt" ] && cells+=("$(basename "$d")"); done
fi
[ ${#cells[@]} -gt 0 ] || { echo "no cells with a policy.pt under $run/cells" >&2; exit 2; }
bin=target/release/cog
[ -x $bin ] || { echo "$bin missing: run cargo build --release first" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cp -r mjcf "$tmp/mjcf"
y=$(python3 -c "print(round(-0.1 + $recess, 6))")
old='<body name="top_drawer" childclass="drawer" pos="0 -0.1 0.075">'
grep -qF "$old" "$tmp/mjcf/drawer.xml" || { echo "mjcf/drawer.xml: top_drawer body not at pos=\"0 -0.1 0.075\"" >&2; exit 2; }
sed -i "s|$old|<body name=\"top_drawer\" childclass=\"drawer\" pos=\"0 $y 0.075\">|" "$tmp/mjcf/drawer.xml"
one() { # cell condition scene
  if [ "$3" = recessed ]; then export COG_MJCF_DIR="$tmp/mjcf"; else unset COG_MJCF_DIR; fi
  $bin eval --checkpoint "$run/cells/$1/policy.pt" --task drawer --condition "$2" --trials "$trials" --seed "$seed" \
    | sed -n 's/.*(\([0-9]*\)\/.*/\1/p' > "$tmp/$1.$2.$3"
}
export -f one; export bin run trials seed tmp
for c in "${cells[@]}"; do for k in open_drawer closed_drawer blocked_top_open blocked_obstacle; do
  for s in committed recessed; do echo "$c $k $s"; done; done; done | xargs -P 2 -L 1 bash -c 'one $0 $1 $2'
echo "top drawer recessed $recess m (body y $y); $trials trials per cell and condition, seed $seed; successes committed -> recessed"
for c in "${cells[@]}"; do
  line="$c:"
  for k in open_drawer closed_drawer blocked_top_open blocked_obstacle; do
    line="$line  $k $(cat "$tmp/$c.$k.committed") -> $(cat "$tmp/$c.$k.recessed")"
  done
  echo "$line"
done
