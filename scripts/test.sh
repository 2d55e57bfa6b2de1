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

step "cargo doc (rustdoc warnings, broken links among them, are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

step "firmware/ (own workspace): fmt, clippy on the thumbv7em target"
(cd firmware && cargo fmt --all -- --check \
  && cargo clippy --release -- -D warnings \
  && cargo clippy --release -p pneu-fw-replay --all-targets \
       --target "$(rustc -vV | sed -n 's/^host: //p')" -- -D warnings)

step "no_std build of pneu-core for thumbv7em-none-eabihf"
cargo build -p pneu-core --target thumbv7em-none-eabihf --no-default-features
cargo build -p pneu-core --target thumbv7em-none-eabihf --no-default-features --features serde

step "cargo package -p pneu-core (builds from the packaged sources alone)"
cargo package -p pneu-core --locked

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

step "peer model: plain Python RK4 of reference-cylinder == pneu-sim (1e-6 relative)"
# benches/peers/reference_cylinder.py's model (standard library only) against
# the pneu-sim binary cargo test just built; its "test result" line counts
# in the total below.
cargo build -p pneu-sim --bin pneu-sim
python3 benches/peers/reference_cylinder.py --pneu-sim target/debug/pneu-sim --check-plain 2>&1 | tee -a "$log"

step "Python package: wheel (maturin) in a venv, pytest, stub check"
# The venv target/pyenv is reused between runs; the wheel is rebuilt and
# reinstalled every run, and the test extras are installed when missing.
pyenv=target/pyenv
if [ ! -x "$pyenv/bin/python" ]; then
  "${PYTHON:-python3}" -m venv "$pyenv"
fi
"$pyenv/bin/python" -m pip install -q --disable-pip-version-check 'maturin>=1.9.4,<2'
# The CLI the metrics-equality test compares with (release, like the wheel).
cargo build --release -p pneu-sim
export PNEU_SIM_BIN="$PWD/target/release/pneu-sim"
wheels=target/wheels-pytest
rm -rf "$wheels"
"$pyenv/bin/maturin" build --release --out "$wheels" --interpreter "$pyenv/bin/python"
wheel=$(ls "$wheels"/pneu-*.whl)
"$pyenv/bin/python" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps "$wheel"
"$pyenv/bin/python" -m pip install -q --disable-pip-version-check "${wheel}[test]"
pylog=$(mktemp)
trap 'rm -f "$log" "$pylog"' EXIT
py_status=0
# From python/tests with importlib imports: the installed wheel is tested,
# not the source folder.
(cd python/tests && MPLBACKEND=Agg ../../"$pyenv"/bin/python -m pytest -q -p no:cacheprovider) 2>&1 \
  | tee "$pylog" || py_status=$?

# One closing line over every test binary (cargo's own last line is often a
# doc-test run with nothing in it) and the pytest summary (`N passed, M
# failed, K errors in ...`; errors count as failures).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i ~ /^passed;?$/) p += $(i-1); if ($i ~ /^failed;?$/) f += $(i-1) } }
     FILENAME == ARGV[2] && / in [0-9.]+s/ && /(passed|failed|error)/ {
       pp = 0; pf = 0
       for (i = 1; i <= NF; i++) { w = $i; gsub(/[,=]/, "", w)
         if (w == "passed") pp = $(i-1); if (w == "failed" || w == "errors" || w == "error") pf += $(i-1) } }
     END { p += pp; f += pf; printf "\ntotal: %d passed, %d failed\n", p, f }' "$log" "$pylog"
exit "$py_status"
