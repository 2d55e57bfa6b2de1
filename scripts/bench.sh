#!/usr/bin/env bash
# Runs every criterion benchmark of the workspace and rewrites the generated
# table in BENCHMARKS.md from what it measured (medians and the 95 %
# confidence interval of the median; machine, date and commit in the header).
#
#   ./scripts/bench.sh                 # all benches, 3 s measurement each
#   ./scripts/bench.sh flow_valve rls  # only these bench targets
#   MEASURE_S=10 ./scripts/bench.sh    # longer measurement
#   ./scripts/bench.sh peers           # only the peer comparison
#
# "peers" (run with every bench, or when named): the reference-cylinder
# scenario in scipy solve_ivp, plain Python RK4 and numba against pneu-sim
# (benches/peers/reference_cylinder.py), in a venv target/bench-venv that
# this script creates with numpy, scipy and numba. The script checks every
# trajectory against pneu-sim first and fails (no table written) if one
# disagrees. PEER_RUNS=N sets its run count (default 7).
set -euo pipefail
cd "$(dirname "$0")/.."
measure=${MEASURE_S:-3}
warm=${WARMUP_S:-1}

peers=0
benches=()
if [ "$#" -gt 0 ]; then
  for b in "$@"; do
    if [ "$b" = peers ]; then peers=1; else benches+=("$b"); fi
  done
else
  mapfile -t benches < <(ls benches/*.rs | xargs -n1 basename | sed 's/\.rs$//')
  peers=1
fi
rm -rf target/criterion target/peers
for b in "${benches[@]}"; do
  cargo bench --bench "$b" -- --warm-up-time "$warm" --measurement-time "$measure" --noplot
done
if [ "$peers" = 1 ]; then
  venv=target/bench-venv
  if ! "$venv/bin/python" -c "import numpy, scipy, numba" 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet numpy scipy numba
  fi
  cargo build --release -p pneu-sim
  "$venv/bin/python" benches/peers/reference_cylinder.py \
    --pneu-sim target/release/pneu-sim --out target/peers/reference_cylinder.json
  benches+=(peers)
fi
python3 scripts/bench_table.py "${benches[@]}"
