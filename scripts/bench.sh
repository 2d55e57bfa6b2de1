#!/usr/bin/env bash
# Runs every criterion benchmark of the workspace and rewrites the generated
# table in BENCHMARKS.md from what it measured (medians and the 95 %
# confidence interval of the median; machine, date and commit in the header).
#
#   ./scripts/bench.sh                 # all benches, 3 s measurement each
#   ./scripts/bench.sh flow_valve rls  # only these bench targets
#   MEASURE_S=10 ./scripts/bench.sh    # longer measurement
set -euo pipefail
cd "$(dirname "$0")/.."
measure=${MEASURE_S:-3}
warm=${WARMUP_S:-1}

if [ "$#" -gt 0 ]; then
  benches=("$@")
else
  mapfile -t benches < <(ls benches/*.rs | xargs -n1 basename | sed 's/\.rs$//')
fi
rm -rf target/criterion
for b in "${benches[@]}"; do
  cargo bench --bench "$b" -- --warm-up-time "$warm" --measurement-time "$measure" --noplot
done
python3 scripts/bench_table.py "${benches[@]}"
