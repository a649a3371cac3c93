#!/usr/bin/env bash
# Fuzzing of the four cargo-fuzz targets in fuzz/ (bvh, manifest, interhuman, c_abi).
#
#   scripts/fuzz.sh --ci              bounded CI run: every checked-in corpus input of every target,
#                                     then 20 s of random mutations per target (FUZZ_SECONDS), in the
#                                     ordinary test build (tests/reliability_fuzz.rs; no extra build)
#   scripts/fuzz.sh [SECONDS] [TARGET...]
#                                     coverage-guided libFuzzer runs with AddressSanitizer (cargo fuzz),
#                                     SECONDS per target (default 300), from fuzz/corpus/TARGET; new
#                                     inputs go to fuzz/work/TARGET (ignored), crashes to
#                                     fuzz/artifacts/TARGET; a summary line per target (executions,
#                                     coverage, corpus size) goes to fuzz/work/summary.txt.
#
# cargo-fuzz needs nightly flags; on stable Rust it runs with RUSTC_BOOTSTRAP=1 (set here).
# Install it once with `cargo install cargo-fuzz`. The first ASan build of the whole crate takes
# a long time (tens of minutes on 2 cores); later ones rebuild only what changed.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

if [[ "${1:-}" == "--ci" ]]; then
    log="$(mktemp)"
    rc=0
    PHYSIINTER_FUZZ_SECONDS="${FUZZ_SECONDS:-20}" cargo test --quiet --test reliability_fuzz -- --nocapture \
        >"$log" 2>&1 || rc=$?
    grep -oE "fuzz [a-z_]+: [0-9]+ corpus.*|test result.*|panicked.*|input saved.*|FAILED.*" "$log" || true
    [[ $rc -eq 0 ]] || tail -60 "$log"
    rm -f "$log"
    exit $rc
fi

secs="${1:-300}"
shift || true
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(bvh manifest interhuman c_abi)
command -v cargo-fuzz >/dev/null || { echo "cargo-fuzz is not installed: cargo install cargo-fuzz" >&2; exit 1; }
[[ -f models/tiny-random/manifest.json ]] || python3 -m training.export --random --out models/tiny-random
export RUSTC_BOOTSTRAP=1
flags=(-O --debug-assertions)
cargo fuzz build "${flags[@]}"
mkdir -p fuzz/work
for t in "${targets[@]}"; do
    mkdir -p "fuzz/work/$t"
    log="fuzz/work/$t.log"
    echo "=== $t: ${secs} s"
    # ORT's own allocations at exit are not ours: leak checking stays on for the library's code
    # paths through LSan's default suppressions only.
    ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}" cargo fuzz run "${flags[@]}" "$t" "fuzz/work/$t" "fuzz/corpus/$t" -- \
        -max_total_time="$secs" -timeout=20 -rss_limit_mb=4096 -max_len=65536 -print_final_stats=1 \
        >"$log" 2>&1 || { echo "$t: FAILED (see $log, fuzz/artifacts/$t)"; tail -40 "$log"; exit 1; }
    runs=$(grep -oE "stat::number_of_executed_units: *[0-9]+" "$log" | grep -oE "[0-9]+$" || echo "?")
    cov=$(grep -oE "cov: [0-9]+ ft: [0-9]+ corp: [0-9]+/[0-9]+[a-zA-Z]*" "$log" | tail -1)
    line="$t: ${secs} s, ${runs} executions, final ${cov}, no crash"
    echo "$line" | tee -a fuzz/work/summary.txt
done
