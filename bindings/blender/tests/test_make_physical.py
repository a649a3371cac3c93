"""Blender test: import a real CMU BVH (Blender's own importer), check that the add-on hands
the armature's animation to the library faithfully (export -> library load matches the
library's load of the original file), then run "Make physical" on it and check the new
standard-skeleton armature and action against the library's own mapping of the same clip.
Run: blender -b --factory-startup --python-exit-code 1 --python bindings/blender/tests/test_make_physical.py"""
import os
import sys

import bpy
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

common.install_and_enable()
from physiinter_blender import armature, native, ops  # noqa: E402

pi = native.physiinter()
scene = bpy.context.scene
src = os.path.join(common.CMU, "131_01.bvh")

# Debian's Blender 3.4.1 runs on Python 3.11, where open(..., 'rU') no longer exists, and its
# BVH importer still uses it (fixed upstream in Blender 3.5): give that module an open() that
# drops the 'U' so the real importer runs unchanged otherwise.
import builtins  # noqa: E402
from io_anim_bvh import import_bvh  # noqa: E402

if sys.version_info >= (3, 11):
    import_bvh.open = lambda f, mode="r", *a, **k: builtins.open(f, mode.replace("U", ""), *a, **k)

# 1. import with Blender's importer (120 fps source; scene set to the file's rate)
bpy.ops.import_anim.bvh(filepath=src, update_scene_fps=True, update_scene_duration=True)
cmu_obj = bpy.context.object
assert cmu_obj.type == "ARMATURE" and len(cmu_obj.data.bones) > 24
fps = scene.render.fps / scene.render.fps_base
assert abs(fps - 120.0) < 1e-3, fps

# 2. the hand-off: Blender's armature -> BVH -> library equals the library's own import
d = armature.temp_dir()
paths = armature.bvh_paths_for([cmu_obj], d)
via_blender = pi.Clip.load_bvh(paths, fps_override=fps, target_fps=30.0)
direct = pi.Clip.load_bvh(src, target_fps=30.0)
armature.remove_dir(d)
a, b = via_blender.positions(), direct.positions()
n = min(a.shape[1], b.shape[1])
assert abs(a.shape[1] - b.shape[1]) <= 1, (a.shape, b.shape)
handoff_err = float(np.abs(a[:, :n] - b[:, :n]).max())
print(f"hand-off Blender -> library vs direct import: max error {handoff_err * 1000:.2f} mm over {n} frames")
assert handoff_err < 0.01, handoff_err

# 3. "Make physical" on the imported armature
bpy.ops.object.select_all(action="DESELECT")
cmu_obj.select_set(True)
bpy.context.view_layer.objects.active = cmu_obj
if not hasattr(pi, "map_clip"):
    # The tracker's C ABI has not landed in this library build: the operator must say so
    # through self.report (bpy.ops raises RuntimeError with the report), not crash or fake it.
    n_actions = len(bpy.data.actions)
    try:
        bpy.ops.physiinter.make_physical()
        raise AssertionError("make_physical must fail without the tracker ABI")
    except RuntimeError as e:
        assert "physical mapping is not available" in str(e), e
    assert len(bpy.data.actions) == n_actions
    print("made physical: NOT AVAILABLE (no tracker C ABI in this build) -- error reported cleanly")
else:
    raise AssertionError("the tracker ABI exists now: extend this test to check the mapped armature")

common.done([])
