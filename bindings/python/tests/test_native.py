"""Loading, prototypes, struct-size checks, type safety and errors of the ctypes layer."""
import ctypes
import os
import re
import subprocess
import sys

import pytest

import physiinter
from physiinter import _native as N


def header_functions(repo):
    text = (repo / "include" / "physiinter.h").read_text()
    return sorted(set(re.findall(r"^\s*(?:[\w\s\*]+?)\b(physiinter_\w+)\(", text, re.M)))


def test_every_header_function_has_a_prototype_and_is_bound(repo):
    names = header_functions(repo)
    assert len(names) >= 20, names
    missing = [n for n in names if n not in N.PROTOTYPES]
    assert not missing, f"functions of include/physiinter.h without argtypes/restype: {missing}"
    lib = physiinter.native()
    unbound = [n for n in names if not lib.has(n[len("physiinter_"):])]
    assert not unbound, f"declared in the header but not exported by {lib.path}: {unbound}"
    for n in names:
        f = getattr(lib.lib, n)
        assert f.argtypes is not None, n


def test_version_handshake():
    assert physiinter.abi_version() == physiinter.ABI_VERSION
    assert re.fullmatch(r"\d+\.\d+\.\d+", physiinter.version())


def test_struct_sizes_match_the_library():
    lib = physiinter.native().lib
    for cls, fn in N.STRUCTS:
        assert N.library_struct_size(lib, cls, fn) == ctypes.sizeof(cls)


class bvh_options_missing_field(ctypes.Structure):
    # deliberately wrong: the real struct has fps_override too
    _fields_ = [("struct_size", ctypes.c_uint32), ("target_fps", ctypes.c_float),
                ("calibrate_floor", ctypes.c_uint8), ("reserved", ctypes.c_uint8 * 3)]


def test_wrong_struct_size_fails_loudly():
    lib = physiinter.native().lib
    with pytest.raises(physiinter.StructSizeError, match="physiinter_bvh_options_default|12 bytes"):
        N.check_struct_size(lib, bvh_options_missing_field, "physiinter_bvh_options_default")


def test_wrong_struct_size_refuses_to_load(monkeypatch):
    # A whole load with one wrong struct definition must fail before any call.
    monkeypatch.setattr(N, "STRUCTS", N.STRUCTS + [(bvh_options_missing_field, "physiinter_bvh_options_default")])
    with pytest.raises(physiinter.StructSizeError, match="refusing to load"):
        N.Native(physiinter.native().path)


def test_wrong_types_raise_not_crash(cmu):
    n = physiinter.native()
    out = ctypes.c_uint32()
    with pytest.raises(ctypes.ArgumentError):
        n.clip_persons("not a clip", ctypes.byref(out))
    with pytest.raises(ctypes.ArgumentError):
        n.clip_persons(12345, ctypes.byref(out))
    gen_ptr = ctypes.POINTER(N.physiinter_generator)()
    with pytest.raises(ctypes.ArgumentError):  # a generator handle where a clip is expected
        n.clip_persons(gen_ptr, ctypes.byref(out))
    with pytest.raises(ctypes.ArgumentError):
        n.status_message("zero", None, 0, None)
    # NULL handles are a status, not a crash
    st = n.clip_persons(ctypes.POINTER(N.physiinter_clip)(), ctypes.byref(out))
    assert st == 100
    with pytest.raises(TypeError):
        physiinter.Clip.load_bvh(42)
    with pytest.raises(TypeError):
        physiinter.Clip.load_bvh([str(cmu / "20_02.bvh"), 3.5])
    with pytest.raises(TypeError):
        physiinter.Clip(7)


def test_errors_carry_status_and_message(cmu, tmp_path):
    with pytest.raises(physiinter.IoError) as e:
        physiinter.Clip.load_bvh(tmp_path / "missing.bvh")
    assert e.value.status == 4 and "missing.bvh" in e.value.message
    assert isinstance(e.value, OSError) and isinstance(e.value, physiinter.PhysiInterError)
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n")
    with pytest.raises(physiinter.ParseError) as e:
        physiinter.Clip.load_bvh(bad)
    assert e.value.status == 3 and "PHYSIINTER_PARSE_ERROR" in str(e.value)
    with pytest.raises(physiinter.InvalidArgumentError):
        physiinter.Clip.load_bvh([])
    assert physiinter.status_message(0) == "success"
    with pytest.raises(physiinter.InvalidArgumentError):
        physiinter.status_message(55)
    assert set(physiinter.ERROR_CLASSES) == {1, 2, 3, 4, 5, 6, 7, 8, 9, *range(100, 108)}


def _probe(env_extra, repo, cwd):
    env = {k: v for k, v in os.environ.items() if k != "PHYSIINTER_LIB"}
    env.update(env_extra)
    code = ("import sys; sys.path.insert(0, %r); import physiinter;"
            "print(physiinter.native().path)") % str(repo / "bindings" / "python")
    return subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True, text=True)


def test_library_search_order(repo, tmp_path):
    # $PHYSIINTER_LIB wins, and a wrong one is an error (no silent fallback)
    r = _probe({"PHYSIINTER_LIB": str(tmp_path / "nope.so")}, repo, tmp_path)
    assert r.returncode != 0 and "nope.so" in r.stderr and "LibraryNotFoundError" in r.stderr
    real = physiinter.native().path
    r = _probe({"PHYSIINTER_LIB": real}, repo, tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == real
    # without it: the source checkout's target/ (the package sits inside the repo)
    r = _probe({}, repo, tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().endswith(("release/" + N.LIB_NAME, "debug/" + N.LIB_NAME))
    # a copy of the package with the library next to it (the dist / Blender layout) uses that
    import shutil
    pkg = tmp_path / "site" / "physiinter"
    shutil.copytree(N.Path(N.__file__).resolve().parent, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    shutil.copy(real, pkg / N.LIB_NAME)
    env = {k: v for k, v in os.environ.items() if k != "PHYSIINTER_LIB"}
    code = "import sys; sys.path.insert(0, %r); import physiinter; print(physiinter.native().path)" % str(pkg.parent)
    r = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str((pkg / N.LIB_NAME).resolve())
    assert N.candidates("/x/y.so") == [N.Path("/x/y.so")]


def test_defaults_come_from_the_sized_functions_and_fill_exactly_the_struct():
    n = physiinter.native()
    for cls, fn in N.STRUCTS:
        assert n.has(fn[len("physiinter_"):] + "_sized"), fn
        s = cls()
        ctypes.memset(ctypes.byref(s), 0xFF, ctypes.sizeof(s))
        assert n.default_struct(s) == 0
        assert s.struct_size == ctypes.sizeof(cls)
        # the same bytes as the old, full-struct function
        old = cls()
        assert getattr(n, fn[len("physiinter_"):])(ctypes.byref(old)) == 0
        assert bytes(s) == bytes(old), cls.__name__


def test_sized_default_writes_at_most_size_bytes_and_refuses_bad_sizes():
    n = physiinter.native()
    size = ctypes.sizeof(N.physiinter_request)
    buf = (ctypes.c_uint8 * (size + 16))()
    ptr = ctypes.cast(buf, ctypes.POINTER(N.physiinter_request))
    # an older caller's 16-byte struct (struct_size, persons, text): 16 bytes, struct_size 16
    ctypes.memset(buf, 0xAB, len(buf))
    assert n.request_default_sized(ptr, 16) == 0
    assert ptr.contents.struct_size == 16 and ptr.contents.persons == 0 and not ptr.contents.text
    assert bytes(buf[16:]) == b"\xab" * (len(buf) - 16)
    # a larger one: the library's struct and size, the rest untouched
    ctypes.memset(buf, 0xAB, len(buf))
    assert n.request_default_sized(ptr, size + 16) == 0
    assert ptr.contents.struct_size == size and bytes(buf[size:]) == b"\xab" * 16
    # 3 (shorter than struct_size) and 12 (half of the `text` pointer): refused, nothing written
    for bad in (0, 3, 12):
        ctypes.memset(buf, 0xAB, len(buf))
        assert n.request_default_sized(ptr, bad) == 104  # PHYSIINTER_INVALID_STRUCT_SIZE
        assert f"`size` is {bad}" in physiinter.last_error_message()
        assert bytes(buf) == b"\xab" * len(buf)
    assert n.request_default_sized(None, size) == 100  # PHYSIINTER_NULL_ARGUMENT


def test_library_struct_size_uses_the_sized_function():
    # the structs without a physiinter_<x>_size() export are sized through *_default_sized
    lib = physiinter.native().lib
    assert N.library_struct_size(lib, N.physiinter_request, "physiinter_request_default") \
        == ctypes.sizeof(N.physiinter_request)
    with pytest.raises(physiinter.StructSizeError, match="refusing to load"):
        N.check_struct_size(lib, bvh_options_missing_field, "physiinter_bvh_options_default")
