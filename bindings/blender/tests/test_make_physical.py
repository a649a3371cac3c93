"""Blender test: import a real CMU BVH (Blender's own importer), check that the add-on hands
the armature's animation to the library faithfully (export -> library load matches the
library's load of the original file), then run "Make physical" on an imported CMU pair and
check the new standard-skeleton armatures and actions (frame and keyframe counts, feet not below
the ground, agreement with the library's own mapping of the same files).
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

# 3. "Make physical" on an imported CMU pair (two armatures, one world frame)
pair = [os.path.join(common.CMU, f) for f in ("20_11.bvh", "21_11.bvh")]
bpy.ops.object.select_all(action="DESELECT")
imported = []
for f in pair:
    bpy.ops.import_anim.bvh(filepath=f, update_scene_fps=True, update_scene_duration=True)
    imported.append(bpy.context.object)
assert [o.name for o in imported] == ["20_11", "21_11"], [o.name for o in imported]
bpy.ops.object.select_all(action="DESELECT")
for o in imported:
    o.select_set(True)
bpy.context.view_layer.objects.active = imported[0]
fps = scene.render.fps / scene.render.fps_base
# What the library makes of the same files at the scene's rate (the operator hands Blender's
# animation over at that rate, without resampling).
direct = pi.Clip.load_bvh(pair, target_fps=None)
assert abs(direct.fps - fps) < 1e-3, (direct.fps, fps)
lib_mapped, lib_report = pi.map_clip(direct)
n_actions = len(bpy.data.actions)
result = bpy.ops.physiinter.make_physical()
assert result == {"FINISHED"}, result
failures = []
phys = [bpy.data.objects.get(o.name + "_physical") for o in imported]
if any(o is None for o in phys):
    failures.append(f"physical armatures missing: {[o.name for o in bpy.data.objects]}")
    common.done(failures)
assert len(bpy.data.actions) == n_actions + 2, (n_actions, len(bpy.data.actions))
frames = lib_mapped.frames
for o in phys:
    act = o.animation_data.action if o.animation_data else None
    if act is None:
        failures.append(f"{o.name}: no action")
        continue
    a, b = act.frame_range
    if int(round(b - a)) + 1 != frames:
        failures.append(f"{o.name}: action spans {a}..{b}, expected {frames} frames")
    counts = {len(fc.keyframe_points) for fc in act.fcurves}
    if counts != {frames}:
        failures.append(f"{o.name}: keyframe counts {sorted(counts)}, expected {frames}")
    if not armature.is_standard(o, pi.JOINT_NAMES):
        failures.append(f"{o.name}: not on the standard skeleton")
    if o.get("physiinter_source") not in ("20_11", "21_11"):
        failures.append(f"{o.name}: physiinter_source {o.get('physiinter_source')}")
if scene.frame_end - scene.frame_start + 1 != frames:
    failures.append(f"scene range {scene.frame_start}..{scene.frame_end}, expected {frames} frames")

# Feet on, not below, the ground (Blender world z = library y) over the whole clip, and the
# evaluated bones agree with the library's own mapping of the same files.
feet = ["left_ankle", "right_ankle", "left_foot", "right_foot"]
lib_pos = lib_mapped.positions()
jidx = {n: i for i, n in enumerate(pi.JOINT_NAMES)}
lowest, worst = 1e9, 0.0
errs = []
for f in range(frames):
    scene.frame_set(scene.frame_start + f)
    for p, o in enumerate(phys):
        for bone in o.pose.bones:
            w = armature.from_blender(o.matrix_world @ bone.head)
            errs.append(float(np.linalg.norm(np.array(w) - lib_pos[p, f, jidx[bone.name]])))
            if bone.name in feet:
                lowest = min(lowest, float((o.matrix_world @ bone.head).z))
mean_err = float(np.mean(errs))
print(f"made physical: {len(phys)} armatures x {frames} frames at {fps:g} fps; lowest foot joint "
      f"{lowest * 1000:.1f} mm above the ground; bones vs the library's mapping: mean "
      f"{mean_err * 1000:.1f} mm, max {max(errs) * 1000:.1f} mm")
if lowest < 0.0:
    failures.append(f"a foot joint is {-lowest * 1000:.1f} mm below the ground")
# The input handed over through Blender differs from the direct import by < 1 cm (step 2);
# the mapped motion may differ a little more, but not by much.
if mean_err > 0.03:
    failures.append(f"physical armatures differ from the library's mapping by {mean_err * 1000:.1f} mm")

# Body surfaces vs the ground, measured by the library on the written animation.
d = armature.temp_dir()
try:
    back = pi.Clip.load_bvh(armature.bvh_paths_for(phys, d), fps_override=fps, target_fps=None,
                            calibrate_floor=False)
finally:
    armature.remove_dir(d)
m_back = back.metrics()
pen_before = lib_report["before"]["penetration_mm"]
print(f"made physical: penetration {pen_before:.2f} mm in the input -> {m_back['penetration_mm']:.2f} mm "
      f"in the written actions")
if m_back["penetration_mm"] > 1.0 or m_back["penetration_mm"] > pen_before:
    failures.append(f"written actions penetrate the ground by {m_back['penetration_mm']:.2f} mm")

# Errors come back through self.report, not a traceback: nothing selected.
bpy.ops.object.select_all(action="DESELECT")
try:
    bpy.ops.physiinter.make_physical()
    failures.append("make_physical ran with nothing selected")
except RuntimeError as e:
    assert "poll" in str(e) or "PhysiInter" in str(e), e

common.done(failures)
