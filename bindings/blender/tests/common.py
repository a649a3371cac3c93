"""Shared by the Blender tests (run inside Blender): install + enable the add-on from its zip,
and locate the repository, the model bundle and the ONNX Runtime library."""
import glob
import os
import subprocess
import sys
import time

import addon_utils
import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
CMU = os.path.normpath(os.path.join(REPO, "..", "shared", "data", "cmu"))
ADDON = "physiinter_blender"


def bundle():
    return os.environ.get("PHYSIINTER_TEST_BUNDLE") or os.path.join(REPO, "models", "tiny-random")


def addon_zip():
    z = os.environ.get("PHYSIINTER_BLENDER_ZIP")
    if z:
        return z
    out = subprocess.run(["python3", os.path.join(REPO, "bindings", "blender", "package.py"),
                          "--model", bundle(), "--out", os.path.join(REPO, "out", "blender")],
                         check=True, capture_output=True, text=True).stdout
    return out.strip().splitlines()[-1]


def install_and_enable():
    """Install the packaged add-on like a user does and enable it; returns the add-on module."""
    z = addon_zip()
    assert os.path.isfile(z), z
    bpy.ops.preferences.addon_install(filepath=z, overwrite=True)
    addon_utils.modules_refresh()
    mod = addon_utils.enable(ADDON, default_set=True, handle_error=None)
    assert mod is not None, "add-on failed to enable"
    assert ADDON in bpy.context.preferences.addons
    # it must run from the installed copy, with its bundled package and library
    assert not os.path.abspath(mod.__file__).startswith(os.path.join(REPO, "bindings")), mod.__file__
    from physiinter_blender import native
    pi = native.physiinter()
    assert pi.__name__ == "physiinter_blender.physiinter", pi.__name__
    assert os.path.dirname(pi.native().path) == os.path.dirname(pi.__file__), pi.native().path
    assert native.model_dir() and native.model_dir().startswith(os.path.dirname(mod.__file__))
    assert native.ort_library() and native.ort_library().startswith(os.path.dirname(mod.__file__))
    return mod


def run_timers_until_done(fn, timeout=180.0):
    """Background Blender runs no timers while a script runs: call the add-on's timer callback
    the way bpy.app.timers would, until it unregisters itself (returns None)."""
    t0 = time.time()
    while True:
        nxt = fn()
        if nxt is None:
            return
        assert time.time() - t0 < timeout, "generation did not finish"
        time.sleep(nxt)


def done(failures):
    if failures:
        for f in failures:
            print("FAIL:", f, file=sys.stderr)
        raise SystemExit(1)
    print("ALL BLENDER CHECKS PASSED")
