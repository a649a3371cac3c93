#!/usr/bin/env bash
# CI smoke pipeline (issue 5): dataset build -> tiny training (a few steps) -> export ->
# the bundle loads in ONNX Runtime and matches PyTorch. Needs the physiinter binary
# (cargo build) and the Python requirements; reads ../shared/data/cmu.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
bin="${PHYSIINTER_BIN:-$root/target/debug/physiinter}"
[ -x "$bin" ] || cargo build --quiet
export PHYSIINTER_BIN="$bin"
export HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1
py="${PHYSIINTER_PYTHON:-python3}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cmu="$root/../shared/data/cmu"
mode=""   # physical mapping on (the paper's data augmentation)
"$bin" dataset build "$cmu" tests/fixtures/interhuman -c training/captions/cmu.json -o "$work/data.npz" $mode > "$work/build.json"
"$py" - "$work/build.json" <<'PY'
import json, sys
b = json.load(open(sys.argv[1])); assert b["samples"] > 0, b; print("smoke: dataset", b["samples"], "samples in", round(b["build_seconds"], 2), "s")
PY
"$py" -m training.train --data "$work/data.npz" --out "$work/run" --config training/config_smoke.json > "$work/train.log"
tail -1 "$work/train.log"
"$py" -m training.export --checkpoint "$work/run/model.pt" --out "$work/bundle" --name smoke > "$work/export.json"
"$py" -m training.check_bundle "$work/bundle" --checkpoint "$work/run/model.pt"
echo "smoke: OK"
