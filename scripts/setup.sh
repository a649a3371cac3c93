#!/usr/bin/env bash
# Idempotent setup: Python packages from requirements.txt, the ONNX Runtime shared library at
# .ort/libonnxruntime.so (from the onnxruntime wheel), the pinned cbindgen, and a release
# build of the crate (library: cdylib + staticlib + rlib, and the CLI). Safe to run repeatedly;
# steps that are already done are skipped. Needs network only for missing packages.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
log() { echo "setup: $*"; }

# 1. Python packages. A Python that is "externally managed" (PEP 668, Debian's system python)
#    gets a virtual environment in .venv that still sees the system's packages.
py="${PHYSIINTER_PYTHON:-python3}"
command -v "$py" >/dev/null || { echo "setup: python3 is required" >&2; exit 1; }
if [[ -x .venv/bin/python ]]; then
    py=.venv/bin/python
elif "$py" - <<'PY'
import os, sys, sysconfig
managed = os.path.exists(os.path.join(sysconfig.get_path("stdlib"), "EXTERNALLY-MANAGED"))
sys.exit(0 if managed and sys.prefix == sys.base_prefix else 1)
PY
then
    log "system Python is externally managed: creating .venv (with system site packages)"
    "$py" -m venv --system-site-packages .venv
    py=.venv/bin/python
fi
log "python packages ($("$py" --version 2>&1))"
"$py" -m pip install -q --disable-pip-version-check -r requirements.txt 2>&1 \
    | grep -v "Running pip as the 'root' user" || true
"$py" -c "import numpy, onnxruntime" || { echo "setup: python packages missing" >&2; exit 1; }

# 2. ONNX Runtime shared library from the wheel, at .ort/libonnxruntime.so.
ort_lib="$("$py" - <<'PY'
import glob, os, onnxruntime
libs = sorted(glob.glob(os.path.join(os.path.dirname(onnxruntime.__file__), "capi", "libonnxruntime.so.*")))
print(libs[-1] if libs else "")
PY
)"
[[ -n "$ort_lib" && -f "$ort_lib" ]] || { echo "setup: libonnxruntime.so.* not found in the onnxruntime wheel" >&2; exit 1; }
mkdir -p .ort
if [[ "$(readlink -f .ort/libonnxruntime.so 2>/dev/null)" != "$(readlink -f "$ort_lib")" ]]; then
    ln -sfn "$ort_lib" .ort/libonnxruntime.so
fi
log "onnx runtime: .ort/libonnxruntime.so -> $ort_lib"

# 3. The pinned cbindgen (the header check regenerates include/physiinter.h with it).
cbindgen_version=0.29.2
if [[ "$(cbindgen --version 2>/dev/null)" != "cbindgen $cbindgen_version" ]]; then
    log "installing cbindgen $cbindgen_version"
    cargo install cbindgen --version "$cbindgen_version" --locked
fi

# 4. Release build of the library and the CLI.
log "cargo build --release"
cargo build --release --quiet
# 5. The small random-weight model bundle the generator tests use (tests/generator.rs exports
#    its own copy if this one is missing; tests/c/test_generate.c and samples read this one).
if [[ ! -f models/tiny-random/manifest.json ]]; then
    log "exporting the random-weight test bundle models/tiny-random"
    "$py" -m training.export --random --out models/tiny-random >/dev/null
fi
log "done"
