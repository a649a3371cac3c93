"""Where the add-on finds the physiinter Python package, the native library, the ONNX Runtime
library and the model bundle (bundled in the add-on zip, else the add-on preferences, else
a source checkout), and the one generator per session."""

import importlib
import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))
_generator = None
_generator_key = None


def physiinter():
    """The physiinter package: the copy bundled in the add-on, else an installed one, else the
    source checkout's bindings/python (when the add-on is run from the repository)."""
    if os.path.isfile(os.path.join(_HERE, "physiinter", "__init__.py")):
        return importlib.import_module(__package__ + ".physiinter")
    try:
        return importlib.import_module("physiinter")
    except ImportError:
        src = os.path.normpath(os.path.join(_HERE, "..", "..", "python"))
        if os.path.isfile(os.path.join(src, "physiinter", "__init__.py")):
            sys.path.insert(0, src)
            return importlib.import_module("physiinter")
        raise ImportError("the physiinter package is not bundled with the add-on nor installed")


def _prefs():
    import bpy
    addon = bpy.context.preferences.addons.get(__package__)
    return addon.preferences if addon else None


def model_dir():
    """The model bundle: preferences, the bundled models/default, $PHYSIINTER_MODEL."""
    p = _prefs()
    if p and p.model_dir:
        return bpy_abspath(p.model_dir)
    bundled = os.path.join(_HERE, "models", "default")
    if os.path.isfile(os.path.join(bundled, "manifest.json")):
        return bundled
    return os.environ.get("PHYSIINTER_MODEL") or None


def ort_library():
    """The ONNX Runtime library: preferences, the bundled lib/, $PHYSIINTER_ORT_LIB."""
    p = _prefs()
    if p and p.ort_library:
        return bpy_abspath(p.ort_library)
    for name in sorted(os.listdir(os.path.join(_HERE, "lib"))) if os.path.isdir(os.path.join(_HERE, "lib")) else []:
        if name.startswith("libonnxruntime.so"):
            return os.path.join(_HERE, "lib", name)
    return os.environ.get("PHYSIINTER_ORT_LIB") or None


def bpy_abspath(p):
    import bpy
    return os.path.abspath(bpy.path.abspath(p))


def generator():
    """The session's generator (loaded on first use, reloaded if the settings change)."""
    global _generator, _generator_key
    key = (model_dir(), ort_library())
    if _generator is None or key != _generator_key:
        pi = physiinter()
        _generator = pi.Generator(key[0], ort_library=key[1])
        _generator_key = key
    return _generator


def reset():
    """Drop the cached generator."""
    global _generator, _generator_key
    if _generator is not None:
        _generator.close()
    _generator = None
    _generator_key = None
