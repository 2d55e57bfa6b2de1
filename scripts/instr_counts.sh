#!/usr/bin/env bash
# Deterministic instruction counts per tick: runs
# `examples/tick_counts.rs` under `valgrind --tool=callgrind` at two tick
# counts N1 < N2 for every controller and the MPI model, f64 and f32, and
# reports (I(N2) - I(N1)) / (N2 - N1) instructions per tick (the setup and
# the input table cost the same at both N, so they cancel). Rewrites its own
# generated section of BENCHMARKS.md with the commit.
#
#   ./scripts/instr_counts.sh              # every path, table in BENCHMARKS.md
#   ./scripts/instr_counts.sh arc mpi      # only these paths, printed only
#   N1=2048 N2=10240 ./scripts/instr_counts.sh
set -euo pipefail
cd "$(dirname "$0")/.."
n1=${N1:-2048}
n2=${N2:-6144}
command -v valgrind >/dev/null || { echo "valgrind not found (apt-get install valgrind)" >&2; exit 1; }

all=(arc arc_motion arc_pressure sync_pair sync_pair_by_value soft_rotary fsbasmc pid mpi)
if [ "$#" -gt 0 ]; then paths=("$@"); write=0; else paths=("${all[@]}"); write=1; fi

cargo build --release --example tick_counts
bin=target/release/examples/tick_counts

count() { # path type n -> instructions collected
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" "$1" "$2" "$3" 2>&1 >/dev/null \
    | sed -n 's/^==[0-9]*== Collected : \([0-9]*\)$/\1/p'
}

rows=()
for p in "${paths[@]}"; do
  row="| \`$p\` |"
  for t in f64 f32; do
    a=$(count "$p" "$t" "$n1")
    b=$(count "$p" "$t" "$n2")
    per=$(( (b - a + (n2 - n1) / 2) / (n2 - n1) ))
    printf '%-13s %s  %6d instructions/tick  (I(%d) = %d, I(%d) = %d)\n' "$p" "$t" "$per" "$n1" "$a" "$n2" "$b"
    row="$row $per |"
  done
  rows+=("$row")
done

[ "$write" = 1 ] || exit 0
commit=$(git rev-parse --short HEAD)
dirty=$(git diff --quiet HEAD -- crates examples || echo " (with uncommitted changes)")
section=$(mktemp)
trap 'rm -f "$section"' EXIT
{
  echo "<!-- BEGIN GENERATED: scripts/instr_counts.sh -->"
  echo
  echo "Measured $(date -u '+%Y-%m-%d %H:%M UTC') at commit \`$commit\`$dirty; $(valgrind --version), $(rustc --version)."
  echo "Command: \`./scripts/instr_counts.sh\` (N1 = $n1, N2 = $n2 ticks; instructions per tick = (I(N2) - I(N1)) / (N2 - N1), release profile)."
  echo
  echo "| path | f64 instructions/tick | f32 instructions/tick |"
  echo "|---|---:|---:|"
  printf '%s\n' "${rows[@]}"
  echo
  echo "<!-- END GENERATED: scripts/instr_counts.sh -->"
} >"$section"
python3 - "$section" <<'PY'
import re, sys
section = open(sys.argv[1]).read().rstrip("\n")
path = "BENCHMARKS.md"
text = open(path).read()
pat = re.compile(r"<!-- BEGIN GENERATED: scripts/instr_counts.sh -->.*?<!-- END GENERATED: scripts/instr_counts.sh -->", re.S)
if pat.search(text):
    text = pat.sub(lambda _: section, text)
else:
    text = text.rstrip("\n") + "\n\n" + section + "\n"
open(path, "w").write(text)
PY
echo "BENCHMARKS.md: instruction-count section rewritten"
