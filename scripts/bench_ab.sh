#!/usr/bin/env bash
# Side-by-side criterion comparison of a base commit with the working tree:
# builds the criterion benches of both, then runs each selected benchmark
# from the two builds alternately, ROUNDS rounds each (the same load for
# both), and prints every round's median and, per benchmark, the median of
# the rounds' medians of each side and their ratio. Nothing is written to
# BENCHMARKS.md: this is for "what did a change do" on a shared machine,
# where runs minutes apart disagree by more than their confidence intervals.
#
#   ./scripts/bench_ab.sh BASE_REV 'control_arc:motion\+pressure f64' \
#       'hysteresis:mpi_10x10/forward_inverse/f64'
#
# Each argument after the revision is BENCH_TARGET:FILTER (a criterion
# filter, a regular expression). ROUNDS (default 3) and MEASURE_S (default
# 2) set the rounds and the measurement time. The base is checked out in a
# detached worktree under target/bench-ab/ and built with its own target
# directory there (BASE_TARGET=DIR uses an existing build instead); `git
# worktree remove --force target/bench-ab/base` removes it.
set -euo pipefail
cd "$(dirname "$0")/.."
[ "$#" -ge 2 ] || { sed -n '2,/^set -euo/{/^#/p}' "$0" >&2; exit 2; }
rev=$1
shift
rounds=${ROUNDS:-3}
measure=${MEASURE_S:-2}
base_rev=$(git rev-parse --verify --quiet "$rev^{commit}") || { echo "bench_ab: unknown revision $rev" >&2; exit 2; }

targets=()
for spec in "$@"; do
  case "$spec" in
    *:*) ;;
    *) echo "bench_ab: '$spec' is not BENCH_TARGET:FILTER" >&2; exit 2 ;;
  esac
  t=${spec%%:*}
  [ -f "benches/$t.rs" ] || { echo "bench_ab: no bench target $t (benches/$t.rs)" >&2; exit 2; }
  targets+=(--bench "$t")
done

if [ -z "${BASE_TARGET:-}" ]; then
  wt=target/bench-ab/base
  if [ -d "$wt" ]; then
    git -C "$wt" checkout -q --detach "$base_rev"
  else
    mkdir -p target/bench-ab
    git worktree add -q --detach "$wt" "$base_rev"
  fi
  BASE_TARGET=$(pwd)/target/bench-ab/target
  (cd "$wt" && CARGO_TARGET_DIR="$BASE_TARGET" cargo bench --no-run "${targets[@]}" >/dev/null)
fi
cargo bench --no-run "${targets[@]}" >/dev/null

# The newest executable of a bench target in a target directory.
exe() { ls -t "$1"/release/deps/"$2"-* | grep -v '\.d$' | head -n 1; }
# One criterion run: prints "id<TAB>median<TAB>unit" per benchmark.
run() {
  "$1" --bench --warm-up-time 1 --measurement-time "$measure" "$2" 2>/dev/null | awk '
    # The time: line of a criterion change report holds percentages: skipped.
    /time:/ { for (i = 1; i <= NF; i++) if ($i ~ /^\[/) { v = $(i + 2); u = $(i + 3); break }
              if (v ~ /%/) next
              id = $0; sub(/ *time:.*/, "", id); if (id == "") id = last; print id "\t" v "\t" u; next }
    NF > 0 && !/^(Benchmarking|Found|Warming|Collecting|Analyzing)/ && !/outlier|change:|thrpt:|Performance|No change|mild|severe/ { last = $0 }'
}

results=$(mktemp)
trap 'rm -f "$results"' EXIT
echo "base $(git rev-parse --short "$base_rev") against the working tree at $(git rev-parse --short HEAD), $rounds rounds, load $(cut -d' ' -f1 /proc/loadavg)"
for spec in "$@"; do
  t=${spec%%:*}
  f=${spec#*:}
  for r in $(seq "$rounds"); do
    for side in base new; do
      dir=$BASE_TARGET
      [ "$side" = new ] && dir=target
      run "$(exe "$dir" "$t")" "$f" | while IFS=$'\t' read -r id v u; do
        printf '%s\t%s\t%s\t%s\t%s\n' "$side" "$r" "$id" "$v" "$u" | tee -a "$results"
      done
    done
  done
done
echo
python3 - "$results" <<'EOF'
import statistics, sys
scale = {"ps": 1e-3, "ns": 1.0, "µs": 1e3, "us": 1e3, "ms": 1e6, "s": 1e9}
runs = {}
for line in open(sys.argv[1]):
    side, _, bench, value, unit = line.rstrip("\n").split("\t")
    runs.setdefault(bench, {}).setdefault(side, []).append(float(value) * scale[unit])
def show(ns):
    for unit, f in (("s", 1e9), ("ms", 1e6), ("us", 1e3)):
        if ns >= f:
            return f"{ns / f:.3f} {unit}"
    return f"{ns:.1f} ns"
print("| benchmark | base median | new median | new / base |")
print("|---|---:|---:|---:|")
for bench, sides in runs.items():
    if "base" in sides and "new" in sides:
        b, n = statistics.median(sides["base"]), statistics.median(sides["new"])
        print(f"| `{bench}` | {show(b)} | {show(n)} | {n / b:.3f} |")
EOF
