#!/usr/bin/env bash
# The project's test command (README): setup, then every test. Fails on the first failure.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
step() { echo; echo "=== $*"; }

step "setup"
scripts/setup.sh
source scripts/env.sh

step "header: regenerate with the pinned cbindgen and compare with include/physiinter.h"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cbindgen --quiet --config cbindgen.toml --output "$tmp/physiinter.h"
if ! diff -u include/physiinter.h "$tmp/physiinter.h"; then
    echo "include/physiinter.h is stale: run cbindgen --config cbindgen.toml --output include/physiinter.h" >&2
    exit 1
fi
echo "header up to date"

step "cargo test --all-targets (benches built, not run)"
cargo test --all-targets --no-run 2>&1 | tee "$tmp/build.log" | grep -v "^\s*\(Compiling\|Executable\)" || true
if grep -qE "^error" "$tmp/build.log"; then
    grep -E "^error" -A8 "$tmp/build.log" >&2
    echo "the build failed" >&2
    exit 1
fi
warnings=0
if grep -qE "^warning" "$tmp/build.log"; then
    warnings=1
    grep -E "^warning" -A6 "$tmp/build.log" >&2
    echo "the build has warnings (keep warnings at zero): the run continues, then fails" >&2
fi
cargo test --lib --bins --tests --examples
step "allocation-free ticks (release: rapier's debug assertions allocate)"
cargo test --release --test tracker_alloc --test ffi_tracker_alloc
step "fuzz targets: corpus + 20 s of mutations each (scripts/fuzz.sh --ci)"; scripts/fuzz.sh --ci
step "cargo test --doc"
cargo test --doc
step "cargo build --benches"
cargo build --benches --quiet
step "cargo doc (no warnings)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --lib --quiet

step "C tests (tests/c/run.sh)"
tests/c/run.sh

step "hosts: samples, C++ wrapper, SDK layout, Python package, Blender add-on (tests/hosts/run.sh)"
tests/hosts/run.sh

step "training: loss unit tests (pytest training/tests) + smoke pipeline (training/smoke.sh)"
cargo build --quiet --bin physiinter
PHYSIINTER_BIN="$PHYSIINTER_TARGET_DIR/debug/physiinter" "$PHYSIINTER_PYTHON" -m pytest -q training/tests
PHYSIINTER_BIN="$PHYSIINTER_TARGET_DIR/debug/physiinter" training/smoke.sh

echo
if [[ "$warnings" == 1 ]]; then
    echo "=== all tests passed, but the build has warnings (see above): failing" >&2
    exit 1
fi
echo "=== all tests passed"
