#!/usr/bin/env bash
# Our CQL step (`cog bench learner`) and the reference implementation's way of taking it
# (scripts/bench_reference.py, PyTorch from Python), alternately, so that both are measured at the
# same moment: this machine's speed moves with its neighbours, a ratio taken side by side does not.
#
#   scripts/bench_side_by_side.sh PYTHON [state|pixels] [threads] [rounds]
#
# PYTHON: an interpreter with torch (python3 -m venv /tmp/pyref && /tmp/pyref/bin/pip install
# torch==2.11.0 numpy). Run it on an otherwise idle machine.
set -euo pipefail
py=${1:?usage: scripts/bench_side_by_side.sh PYTHON [state|pixels] [threads] [rounds]}
obs=${2:-state}
threads=${3:-2}
rounds=${4:-2}
steps=60
[ "$obs" = pixels ] && steps=10
here=$(cd "$(dirname "$0")/.." && pwd)
cargo build --release --quiet --bin cog --manifest-path "$here/Cargo.toml"
for r in $(seq 1 "$rounds"); do
    echo "round $r"
    "$py" "$here/scripts/bench_reference.py" --obs "$obs" --threads "$threads" --steps "$steps"
    "$here/target/release/cog" bench learner --obs "$obs" --threads "$threads" --steps "$steps" | grep -E '^\| (CQL|SAC)|sgemm|floor'
done
