"""Shared fixtures: the repository, the CMU data, the model bundle and ONNX Runtime library."""
import glob
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
if not os.environ.get("PHYSIINTER_PYTEST_INSTALLED"):
    sys.path.insert(0, str(HERE.parent))  # the package from the source tree

import physiinter  # noqa: E402

CMU = (REPO / ".." / "shared" / "data" / "cmu").resolve()


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def cmu():
    if not CMU.is_dir():
        pytest.fail(f"CMU data missing at {CMU} (clone the repository next to shared/)")
    return CMU


def ort_library():
    env = os.environ.get("PHYSIINTER_ORT_LIB")
    if env and Path(env).is_file():
        return env
    local = REPO / ".ort" / "libonnxruntime.so"
    if local.exists():
        return str(local.resolve())
    import onnxruntime
    libs = sorted(glob.glob(os.path.join(os.path.dirname(onnxruntime.__file__), "capi", "libonnxruntime.so.*")))
    if not libs:
        pytest.fail("no ONNX Runtime library (run scripts/setup.sh)")
    return libs[-1]


def bundle_dir():
    env = os.environ.get("PHYSIINTER_TEST_BUNDLE")
    if env:
        return Path(env)
    for name in ("tiny-random", "default"):
        d = REPO / "models" / name
        if (d / "manifest.json").is_file():
            return d
    d = REPO / "models" / "tiny-random"
    subprocess.run([sys.executable, "-m", "training.export", "--random", "--out", str(d)],
                   cwd=REPO, check=True)
    return d


@pytest.fixture(scope="session")
def generator():
    g = physiinter.Generator(bundle_dir(), ort_library=ort_library(), threads=2)
    yield g
    g.close()
