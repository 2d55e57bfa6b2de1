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

step "qemu-system-arm (firmware-in-the-loop test, tests/firmware_qemu.rs)"
# Debian's package; installed only if missing. A failed install stops the
# run here (set -e), it is never skipped.
if ! command -v qemu-system-arm >/dev/null 2>&1; then
  if [ "$(id -u)" -eq 0 ]; then sudo=""; else sudo="sudo"; fi
  $sudo apt-get update
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y qemu-system-arm
  command -v qemu-system-arm >/dev/null 2>&1 \
    || { echo "qemu-system-arm is still missing after apt-get install" >&2; exit 1; }
fi
qemu-system-arm --version | sed -n 1p

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (all targets, warnings are errors)"
cargo clippy --workspace --all-targets -- -D warnings

step "firmware/ (own workspace): fmt, clippy on the thumbv7em target"
(cd firmware && cargo fmt --all -- --check \
  && cargo clippy --release -- -D warnings \
  && cargo clippy --release -p pneu-fw-replay --all-targets \
       --target "$(rustc -vV | sed -n 's/^host: //p')" -- -D warnings)

step "no_std build of pneu-core for thumbv7em-none-eabihf"
cargo build -p pneu-core --target thumbv7em-none-eabihf --no-default-features
cargo build -p pneu-core --target thumbv7em-none-eabihf --no-default-features --features serde

step "cargo test --workspace"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
cargo test --workspace 2>&1 | tee "$log"

# One closing line over every test binary (cargo's own last line is often a
# doc-test run with nothing in it).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i ~ /^passed;?$/) p += $(i-1); if ($i ~ /^failed;?$/) f += $(i-1) } }
     END { printf "\ntotal: %d passed, %d failed\n", p, f }' "$log"
