#!/usr/bin/env bash
# Long soak runs (not in CI; CI runs the bounded versions inside `cargo test`):
#   - one tracker world (2 agents, CMU 131_01 played back and forth) for SOAK_TICKS ticks
#     (default 1000000 = 9.3 h of simulated time at 30 Hz): RSS after warm-up and at the end,
#     non-finite ticks (must be 0), failure ticks;
#   - SOAK_CALLS generate calls on the random-weight bundle (default 20000): RSS flat.
# Figures are printed and appended to out/soak.txt. Usage: scripts/soak.sh [tracker|generate]...
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
mkdir -p out
what=("$@")
[[ ${#what[@]} -gt 0 ]] || what=(tracker generate)
for w in "${what[@]}"; do
    case "$w" in
        tracker)
            t0=$(date +%s)
            PHYSIINTER_SOAK_TICKS="${SOAK_TICKS:-1000000}" cargo test --quiet --test reliability_tracker -- \
                --exact soak_one_world --nocapture 2>&1 | grep -E "tracker soak|test result|panicked" | tee -a out/soak.txt
            echo "tracker soak wall time: $(( $(date +%s) - t0 )) s" | tee -a out/soak.txt ;;
        generate)
            t0=$(date +%s)
            PHYSIINTER_SOAK_CALLS="${SOAK_CALLS:-20000}" cargo test --quiet --test reliability_soak -- \
                --nocapture 2>&1 | grep -E "generate soak|test result|panicked" | tee -a out/soak.txt
            echo "generate soak wall time: $(( $(date +%s) - t0 )) s" | tee -a out/soak.txt ;;
        *) echo "unknown soak '$w' (tracker|generate)" >&2; exit 2 ;;
    esac
done
