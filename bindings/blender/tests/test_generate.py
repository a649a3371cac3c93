"""Blender test: install the add-on zip, generate a clip through the operator (worker thread,
progress, timer-applied result), and check the armatures, keyframes and bone positions
against the library's own output; also Cancel and the error path.
Run: blender -b --factory-startup --python-exit-code 1 --python bindings/blender/tests/test_generate.py"""
import os
import sys

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import common  # noqa: E402

mod = common.install_and_enable()
from physiinter_blender import armature, native, ops  # noqa: E402

pi = native.physiinter()
scene = bpy.context.scene
s = scene.physiinter
print("PhysiInter", pi.version(), "from", pi.native().path)

# 1. the error path: an empty prompt is reported (self.report ERROR -> RuntimeError in bpy.ops)
s.prompt = "   "
try:
    bpy.ops.physiinter.generate()
    raise AssertionError("an empty prompt must be refused")
except RuntimeError as e:
    assert "enter a prompt" in str(e), e

# 2. generate
s.prompt = "two people shake hands"
s.seconds = 2.0
s.seed = 11
s.physics = True  # the generator runs the physical mapping (Rust side)
colls_before = set(bpy.data.collections.keys())
assert bpy.ops.physiinter.generate() == {"FINISHED"}
assert s.running and bpy.app.timers.is_registered(ops.poll_job)
seen = []
orig = ops.poll_job


def watch():
    r = orig()
    seen.append(s.progress)
    return r


common.run_timers_until_done(watch)
bpy.app.timers.unregister(ops.poll_job) if bpy.app.timers.is_registered(ops.poll_job) else None
assert not s.running and s.status.startswith("Done"), s.status
assert seen == sorted(seen) and seen[-1] == 1.0, seen
new = set(bpy.data.collections.keys()) - colls_before
assert len(new) == 1, new
coll = bpy.data.collections[new.pop()]
assert coll.name == s.last_collection
arms = sorted((o for o in coll.objects if o.type == "ARMATURE"), key=lambda o: o["physiinter_person"])

# the library's own output for the same request
gen = pi.Generator(native.model_dir(), ort_library=native.ort_library())
ref = gen.generate("two people shake hands", seconds=2.0, seed=11, physics=True)
pos = ref.positions()
P, F = pos.shape[:2]
assert len(arms) == P == 2, [o.name for o in coll.objects]
assert scene.frame_start == 1 and scene.frame_end == F, (scene.frame_start, scene.frame_end)
assert abs(scene.render.fps / scene.render.fps_base - ref.fps) < 1e-3

for o in arms:
    assert sorted(b.name for b in o.data.bones) == sorted(pi.JOINT_NAMES)
    assert all((o.data.bones[n].parent.name if o.data.bones[n].parent else None) == (pi.JOINT_NAMES[q] if q >= 0 else None) for n, q in zip(pi.JOINT_NAMES, pi.PARENTS))
    act = o.animation_data.action
    assert act is not None
    rot_curves = [fc for fc in act.fcurves if fc.data_path.endswith("rotation_quaternion")]
    loc_curves = [fc for fc in act.fcurves if fc.data_path.endswith("location")]
    assert len(rot_curves) == 24 * 4 and len(loc_curves) == 3, (len(rot_curves), len(loc_curves))
    assert all(len(fc.keyframe_points) == F for fc in act.fcurves)
    assert all(fc.data_path == 'pose.bones["pelvis"].location' for fc in loc_curves)

worst = 0.0
checked = 0
for f in (1, F // 2, F):
    scene.frame_set(f)
    for p, o in enumerate(arms):
        for j in (0, 4, 7, 10, 15, 20, 21, 22):
            name = pi.JOINT_NAMES[j]
            w = o.matrix_world @ o.pose.bones[name].head
            got = armature.from_blender(w)
            err = max(abs(got[k] - float(pos[p, f - 1, j, k])) for k in range(3))
            worst = max(worst, err)
            checked += 1
print(f"bone heads vs library positions: {checked} checked, worst error {worst * 1000:.3f} mm")
assert worst < 2e-3, worst

# the motion really moves (not a static pose) and the root moves with it
scene.frame_set(1)
a = arms[0].matrix_world @ arms[0].pose.bones["left_wrist"].head
scene.frame_set(F)
b = arms[0].matrix_world @ arms[0].pose.bones["left_wrist"].head
assert (a - b).length > 1e-3

# the way back (what "Make physical" sends the library): the armatures exported as BVH and
# loaded by the library reproduce the generated clip
d = armature.temp_dir()
back = pi.Clip.load_bvh(armature.bvh_paths_for(arms, d), target_fps=None, calibrate_floor=False)
armature.remove_dir(d)
assert back.shape == (P, F) and abs(back.fps - ref.fps) < 1e-3, (back.shape, back.fps)
back_err = float(abs(back.positions() - pos).max())
print(f"armatures -> BVH -> library vs generated clip: max error {back_err * 1000:.3f} mm")
assert back_err < 2e-3, back_err

# 3. cancel: a long generation is cancelled, nothing is added
s.seconds = 10.0
n_colls = len(bpy.data.collections)
assert bpy.ops.physiinter.generate() == {"FINISHED"}
assert bpy.ops.physiinter.cancel() == {"FINISHED"}
common.run_timers_until_done(ops.poll_job)
assert s.status == "Cancelled" and not s.running, s.status
assert len(bpy.data.collections) == n_colls

# 4. disable cleanly
import addon_utils  # noqa: E402
addon_utils.disable(common.ADDON, default_set=True)
assert common.ADDON not in bpy.context.preferences.addons
common.done([])
