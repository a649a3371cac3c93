# Sourced by the other scripts (and usable by hand: `source scripts/env.sh`): where the
# project's Python and ONNX Runtime library are. Does not install anything.
_physiinter_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ -x "$_physiinter_root/.venv/bin/python" ]]; then
    export PHYSIINTER_PYTHON="$_physiinter_root/.venv/bin/python"
    export PATH="$_physiinter_root/.venv/bin:$PATH"
else
    export PHYSIINTER_PYTHON="${PHYSIINTER_PYTHON:-$(command -v python3)}"
fi
export PHYSIINTER_ORT_LIB="${PHYSIINTER_ORT_LIB:-$_physiinter_root/.ort/libonnxruntime.so}"
export PHYSIINTER_TARGET_DIR="${CARGO_TARGET_DIR:-$_physiinter_root/target}"
export PHYSIINTER_BIN="$PHYSIINTER_TARGET_DIR/release/physiinter"
unset _physiinter_root
