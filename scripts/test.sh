#!/usr/bin/env bash
# Runs every check of the project. Installs what it needs (rustup target and
# components) itself, so it works on a fresh machine.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n== %s\n' "$*"; }

step "toolchain: rustfmt, clippy, thumbv7em-none-eabihf"
installed_components=$(rustup component list --installed)
for c in rustfmt clippy; do
  grep -q "^$c" <<<"$installed_components" || rustup component add "$c"
done
rustup target list --installed | grep -qx thumbv7em-none-eabihf \
  || rustup target add thumbv7em-none-eabihf

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (all targets, warnings are errors)"
cargo clippy --workspace --all-targets -- -D warnings

step "no_std build of pneu-core for thumbv7em-none-eabihf"
cargo build -p pneu-core --target thumbv7em-none-eabihf --no-default-features
cargo build -p pneu-core --target thumbv7em-none-eabihf --no-default-features --features serde

step "fuzz: ${PNEU_FUZZ_SECONDS:-20} s per cargo-fuzz target (fuzz/, RELIABILITY.md)"
# Needs a nightly toolchain; installs cargo-fuzz if missing. Skipped (and
# said so) when either is unavailable: the committed corpus is replayed by
# tests/fuzz_corpus.rs in `cargo test` anyway.
if ! rustup toolchain list | grep -q '^nightly'; then
  echo "SKIPPED: no nightly toolchain (rustup toolchain install nightly enables fuzzing)"
elif ! cargo +nightly fuzz --version >/dev/null 2>&1 && ! cargo install cargo-fuzz --locked; then
  echo "SKIPPED: cargo-fuzz is not installed and could not be installed"
else
  for target in $(cd fuzz && cargo +nightly fuzz list); do
    # New corpus entries go to a scratch directory; the committed corpus
    # only seeds the run. A crash fails this script.
    new_units=$(mktemp -d)
    fuzz_log=$(mktemp)
    if (cd fuzz && cargo +nightly fuzz run "$target" "$new_units" "corpus/$target" -- \
          -max_total_time="${PNEU_FUZZ_SECONDS:-20}" -print_final_stats=1) >"$fuzz_log" 2>&1; then
      grep -E '^Done [0-9]+ runs' "$fuzz_log" | sed "s/^/$target: /"
    else
      tail -n 40 "$fuzz_log"
      echo "fuzz target $target FAILED (the crash input is in fuzz/artifacts/$target/)"
      exit 1
    fi
    rm -rf "$new_units" "$fuzz_log"
  done
fi

step "cargo test --workspace"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
cargo test --workspace 2>&1 | tee "$log"

# One closing line over every test binary (cargo's own last line is often a
# doc-test run with nothing in it).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i ~ /^passed;?$/) p += $(i-1); if ($i ~ /^failed;?$/) f += $(i-1) } }
     END { printf "\ntotal: %d passed, %d failed\n", p, f }' "$log"
