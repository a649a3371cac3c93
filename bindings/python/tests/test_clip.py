"""Clips over the ABI: BVH load/save, numpy layouts, FK consistency, skeleton convention."""
import re

import numpy as np
import pytest

import physiinter
from physiinter.skeleton import forward, rest_offsets


@pytest.fixture(scope="module")
def pair(cmu):
    c = physiinter.Clip.load_bvh([cmu / "20_02.bvh", cmu / "21_02.bvh"])
    yield c
    c.close()


def test_shapes_and_layout(pair):
    p, f = pair.shape
    assert p == 2 and f > 10 and pair.fps == pytest.approx(30.0)
    pos, rot = pair.positions(), pair.rotations()
    assert pos.shape == (2, f, 24, 3) and rot.shape == (2, f, 24, 4)
    assert pos.dtype == np.float32 and np.isfinite(pos).all() and np.isfinite(rot).all()
    assert np.allclose(np.linalg.norm(rot, axis=-1), 1.0, atol=1e-4)
    assert np.allclose(rot[:, :, 22:], [0, 0, 0, 1])  # hands are not articulated
    # floor calibrated, Y up: the lowest foot joint is near the ground, the head above the pelvis
    assert abs(pos[:, :, [7, 8, 10, 11], 1].min()) < 0.1
    assert (pos[:, :, 15, 1] > pos[:, :, 0, 1]).mean() > 0.95
    # two different people, not a copy
    assert np.abs(pos[0, :, 0] - pos[1, :, 0]).max() > 0.2


def test_positions_are_fk_of_rotations(pair):
    pos, rot = pair.positions(), pair.rotations()
    off = rest_offsets(pos[0, 0], rot[0, 0])  # from one frame ...
    fk = forward(off, pos[..., 0, :], rot)     # ... reproduces every frame of both persons
    assert np.abs(fk - pos).max() < 1e-4
    # the offsets are a plausible human: thigh ~0.39 m
    assert 0.3 < np.linalg.norm(off[4]) < 0.5


def test_save_and_reload_roundtrip(pair, tmp_path):
    files = pair.save_bvh(tmp_path / "out")
    assert [f.name for f in files] == ["out_0.bvh", "out_1.bvh"] and all(f.is_file() for f in files)
    back = physiinter.Clip.load_bvh(files, calibrate_floor=False)
    assert back.shape == pair.shape
    assert np.abs(back.positions() - pair.positions()).max() < 2e-3
    # the library's BVH hierarchy is the convention the bindings hard-code
    text = files[0].read_text()
    names = re.findall(r"(?:ROOT|JOINT)\s+(\w+)", text)
    assert tuple(names) == physiinter.JOINT_NAMES[: len(names)] or set(names) <= set(physiinter.JOINT_NAMES)
    stack, parents, order = [], {}, []
    for tok in re.findall(r"(?:ROOT|JOINT)\s+\w+|End Site|\{|\}", text.split("MOTION")[0]):
        if tok == "{":
            continue
        if tok == "}":
            stack.pop()
            continue
        name = tok.split()[-1] if tok != "End Site" else None
        parents[name] = stack[-1] if stack and stack[-1] else None
        order.append(name)
        stack.append(name)
    for name in order:
        if name:
            j = physiinter.JOINT_NAMES.index(name)
            par = physiinter.PARENTS[j]
            assert parents[name] == (physiinter.JOINT_NAMES[par] if par >= 0 else None), name


def test_resample_and_close(cmu):
    c = physiinter.Clip.load_bvh(cmu / "131_01.bvh", target_fps=None)
    assert c.fps == pytest.approx(120.0) and c.persons == 1
    c60 = physiinter.Clip.load_bvh(cmu / "131_01.bvh", target_fps=60)
    assert abs(c60.frames * 2 - c.frames) <= 2
    c.close()
    c.close()
    with pytest.raises(ValueError, match="closed"):
        c.positions()
    with physiinter.Clip.load_bvh(cmu / "131_01.bvh") as c2:
        assert c2.frames > 0
    assert "closed" in repr(c2)
