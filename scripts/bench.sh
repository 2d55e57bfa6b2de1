#!/usr/bin/env bash
# The project's one benchmark command. With no argument it
# runs every suite below and rewrites the generated sections of
# BENCHMARKS.md from what it measured (machine, date, commit and load
# average in each header; medians with their ranges, never single runs):
#
#   criterion  every criterion bench in benches/ (per-call latency, and
#              simulated seconds per wall second of every scenario);
#              scripts/bench_table.py writes the table
#   peers      reference-cylinder in scipy solve_ivp, plain Python RK4,
#              numba and pneu.simulate against pneu-sim, after checking that
#              all of them give the same trajectory
#              (benches/peers/reference_cylinder.py)
#   python     pneu.simulate vs the pneu-sim command and sweep throughput
#              (scripts/bench_py.py), controller update and MPI throughput
#              from Python (scripts/bench_models.py, printed)
#   instr      callgrind instructions per tick (scripts/instr_counts.sh)
#   firmware   .text/.data/.bss of the Cortex-M4 example and its soft-float
#              check (scripts/firmware_size.sh; needs qemu-system-arm)
#   m4         instructions per tick of every controller on the emulated
#              Cortex-M4, with its divisions, square roots and libm calls
#              (scripts/m4_cost.py; needs qemu-system-arm)
#   logcost    pneu-sim run with its MCAP log on disk, per compression,
#              against --no-log (scripts/log_cost.py)
#
#   ./scripts/bench.sh                  # everything
#   ./scripts/bench.sh flow_valve rls   # only these criterion targets
#   ./scripts/bench.sh peers instr      # only these suites
#   MEASURE_S=10 ./scripts/bench.sh     # longer criterion measurement
#   PEER_RUNS=N                         # peer script run count
#
# The Python suites use the venv target/bench-venv (numpy, scipy, numba,
# maturin and the pneu wheel built from this tree), created here.
# The development machine has 2 cores shared with other work: run this when
# it is quiet and compare rows of one run with each other.
set -euo pipefail
cd "$(dirname "$0")/.."
measure=${MEASURE_S:-3}
warm=${WARMUP_S:-1}

suites=()
benches=()
if [ "$#" -gt 0 ]; then
  for b in "$@"; do
    case "$b" in
      peers|python|instr|firmware|m4|logcost) suites+=("$b") ;;
      criterion) mapfile -t -O "${#benches[@]}" benches < <(ls benches/*.rs | xargs -n1 basename | sed 's/\.rs$//') ;;
      *) benches+=("$b") ;;
    esac
  done
else
  mapfile -t benches < <(ls benches/*.rs | xargs -n1 basename | sed 's/\.rs$//')
  suites=(peers python instr firmware m4 logcost)
fi
want() { local s; for s in "${suites[@]}"; do [ "$s" = "$1" ] && return 0; done; return 1; }

venv=target/bench-venv
bench_venv() {
  if ! "$venv/bin/python" -c "import numpy, scipy, numba, maturin" 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check numpy scipy numba 'maturin>=1.9.4,<2'
  fi
  # The wheel of this tree (release), for pneu.simulate and the bindings.
  rm -rf target/wheels-bench
  "$venv/bin/maturin" build --release --out target/wheels-bench --interpreter "$venv/bin/python"
  "$venv/bin/pip" install --quiet --disable-pip-version-check --force-reinstall target/wheels-bench/pneu-*.whl
}

rm -rf target/criterion target/peers
for b in "${benches[@]}"; do
  cargo bench --bench "$b" -- --warm-up-time "$warm" --measurement-time "$measure" --noplot
done
if want peers || want python; then
  cargo build --release -p pneu-sim
  bench_venv
fi
if want peers; then
  "$venv/bin/python" benches/peers/reference_cylinder.py \
    --pneu-sim target/release/pneu-sim --out target/peers/reference_cylinder.json
  benches+=(peers)
fi
if [ "${#benches[@]}" -gt 0 ]; then
  python3 scripts/bench_table.py "${benches[@]}"
fi
if want python; then
  PNEU_SIM_BIN="$PWD/target/release/pneu-sim" "$venv/bin/python" scripts/bench_py.py
  "$venv/bin/python" scripts/bench_models.py
fi
if want instr; then
  ./scripts/instr_counts.sh
fi
if want firmware; then
  ./scripts/firmware_size.sh
fi
if want m4; then
  python3 scripts/m4_cost.py --write
fi
if want logcost; then
  cargo build --release -q -p pneu-sim
  python3 scripts/log_cost.py --write BENCHMARKS.md
fi
