"""Metrics over the ABI: a real CMU pair's physical metrics, tracking error, output-struct
size checks."""
import ctypes
import math

import pytest

import physiinter
from physiinter import _native as N
from physiinter.core import fill_output_struct

KEYS = {"persons", "frames", "fps", "penetration_mm", "float_mm", "foot_contact_mm", "skate_cm_s",
        "pfc", "interpenetration_cm3", "mpjpe_pos_rot_mm", "jerk_m_s3"}


@pytest.fixture(scope="module")
def pair(cmu):
    with physiinter.Clip.load_bvh([cmu / "20_02.bvh", cmu / "21_02.bvh"]) as c:
        yield c


def test_metrics_of_a_cmu_pair(pair):
    m = pair.metrics()
    assert set(m) == KEYS
    assert (m["persons"], m["frames"]) == pair.shape and m["fps"] == pytest.approx(30.0)
    for k in KEYS - {"persons", "frames"}:
        assert math.isfinite(m[k]) and m[k] >= 0.0, (k, m[k])
    assert m["foot_contact_mm"] == pytest.approx(m["penetration_mm"] + m["float_mm"], abs=1e-3)
    assert m["mpjpe_pos_rot_mm"] < 1.0  # imported clips are FK-consistent
    assert m["foot_contact_mm"] < 200.0  # calibrated to the floor: feet near y = 0


def test_single_person_has_no_interpenetration(cmu):
    with physiinter.Clip.load_bvh(cmu / "131_01.bvh") as c:
        m = c.metrics()
    assert m["persons"] == 1 and m["interpenetration_cm3"] is None


def test_tracking_error(pair, cmu, tmp_path):
    assert pair.tracking_error_mm(pair) == 0.0
    files = pair.save_bvh(tmp_path / "rt")
    with physiinter.Clip.load_bvh(files, calibrate_floor=False) as back:
        assert 0.0 <= pair.tracking_error_mm(back) < 2.0
    with physiinter.Clip.load_bvh([cmu / "21_02.bvh", cmu / "20_02.bvh"]) as swapped:
        assert pair.tracking_error_mm(swapped) > 100.0  # two different people
    with physiinter.Clip.load_bvh(cmu / "131_01.bvh") as single:
        with pytest.raises(physiinter.InvalidArgumentError):
            pair.tracking_error_mm(single)
    with pytest.raises(TypeError):
        pair.tracking_error_mm("clip")


class metrics_with_extra_field(ctypes.Structure):
    # deliberately wrong: a field the library does not have
    _fields_ = N.physiinter_metrics._fields_ + [("newer_field", ctypes.c_float)]


def test_output_struct_size_mismatch_fails_loudly(pair):
    n = physiinter.native()
    m = fill_output_struct(n.clip_metrics, pair.ptr, N.physiinter_metrics)
    assert m.struct_size == ctypes.sizeof(N.physiinter_metrics)
    with pytest.raises(physiinter.StructSizeError, match="filled"):
        fill_output_struct(n.clip_metrics, pair.ptr, metrics_with_extra_field)
    bad = N.physiinter_metrics()
    bad.struct_size = 3  # below any valid size: the library refuses
    assert n.clip_metrics(pair.ptr, ctypes.byref(bad)) == 104


def test_output_struct_checked_at_load(monkeypatch):
    lib = physiinter.native().lib
    assert N.library_struct_size(lib, N.physiinter_metrics, None) == ctypes.sizeof(N.physiinter_metrics)
    wrong = type("physiinter_metrics", (ctypes.Structure,), {"_fields_": metrics_with_extra_field._fields_})
    monkeypatch.setattr(N, "OUTPUT_STRUCTS", [wrong])
    with pytest.raises(physiinter.StructSizeError, match="refusing to load"):
        N.Native(physiinter.native().path)
