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

step "cargo test --workspace"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
cargo test --workspace 2>&1 | tee "$log"

step "peer model: plain Python RK4 of reference-cylinder == pneu-sim (1e-6 relative)"
# benches/peers/reference_cylinder.py's model (standard library only) against
# the pneu-sim binary cargo test just built; its "test result" line counts
# in the total below.
cargo build -p pneu-sim --bin pneu-sim
python3 benches/peers/reference_cylinder.py --pneu-sim target/debug/pneu-sim --check-plain 2>&1 | tee -a "$log"

# One closing line over every test binary (cargo's own last line is often a
# doc-test run with nothing in it).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i ~ /^passed;?$/) p += $(i-1); if ($i ~ /^failed;?$/) f += $(i-1) } }
     END { printf "\ntotal: %d passed, %d failed\n", p, f }' "$log"
