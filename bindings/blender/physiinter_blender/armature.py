"""Clips to Blender and back: one armature per person on the standard skeleton with keyframed
quaternion rotations and root motion (library space Y up, turned Z up by the object's
transform), and selected armatures' animation out to BVH files the library reads."""

import math
import os

import bpy
import numpy as np
from mathutils import Matrix, Quaternion, Vector

# Library space (Y up, facing +Z) -> Blender world (Z up, facing -Y): +90 degrees about X.
Y_UP_TO_Z_UP = Matrix.Rotation(math.pi / 2.0, 4, "X")
# Which child a bone points at when a joint has several.
_MAIN_CHILD = {0: 3, 9: 12}
_LEAF_LENGTH = 0.08


def to_blender(v):
    """A library-space point (x, y, z) in Blender world coordinates."""
    return Y_UP_TO_Z_UP @ Vector(v)


def from_blender(v):
    """A Blender world point as library-space (x, y, z)."""
    return tuple(Y_UP_TO_Z_UP.inverted() @ Vector(v))


def rest_positions(offsets, parents):
    """Rest joint positions with the feet on y = 0."""
    rest = np.zeros((len(parents), 3))
    for j, p in enumerate(parents):
        if p >= 0:
            rest[j] = rest[p] + offsets[j]
    rest[:, 1] -= rest[:, 1].min()
    return rest


def _tails(rest, parents):
    tails = np.zeros_like(rest)
    children = {j: [c for c, p in enumerate(parents) if p == j] for j in range(len(parents))}
    for j in range(len(parents)):
        kids = children[j]
        if kids:
            c = _MAIN_CHILD.get(j, kids[0])
            d = rest[c] - rest[j]
            if np.linalg.norm(d) < 1e-4:
                d = np.array([0.0, _LEAF_LENGTH, 0.0])
            tails[j] = rest[j] + d
        else:
            p = parents[j]
            d = rest[j] - rest[p]
            n = np.linalg.norm(d)
            d = d / n * _LEAF_LENGTH if n > 1e-6 else np.array([0.0, _LEAF_LENGTH, 0.0])
            tails[j] = rest[j] + d
    return tails


def build_armature(name, collection, joint_names, parents, offsets, root, local_q, fps):
    """Create an armature object `name` in `collection` on the skeleton (`offsets` 24x3) and
    key `local_q` (frames x 24 x 4, xyzw, parent-relative) and `root` (frames x 3, library
    space) on frames 1..F. Returns the object."""
    scene = bpy.context.scene
    rest = rest_positions(offsets, parents)
    tails = _tails(rest, parents)

    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    collection.objects.link(obj)
    obj.matrix_world = Y_UP_TO_Z_UP
    obj["physiinter_skeleton"] = "standard"

    view_layer = bpy.context.view_layer
    prev_active = view_layer.objects.active
    view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    ebones = []
    for j, jn in enumerate(joint_names):
        eb = arm.edit_bones.new(jn)
        eb.head = Vector(rest[j])
        eb.tail = Vector(tails[j])
        eb.roll = 0.0
        ebones.append(eb)
    for j, p in enumerate(parents):
        if p >= 0:
            ebones[j].parent = ebones[p]
            ebones[j].use_connect = False
    bpy.ops.object.mode_set(mode="OBJECT")
    view_layer.objects.active = prev_active

    apply_person_to_armature(obj, joint_names, parents, root, local_q, name + "_action")
    return obj


def _key(action, path, index, group, frames, values):
    fc = action.fcurves.new(path, index=index, action_group=group)
    kp = fc.keyframe_points
    kp.add(len(frames))
    co = np.empty(2 * len(frames), dtype=np.float64)
    co[0::2] = frames
    co[1::2] = values
    kp.foreach_set("co", co)
    kp.foreach_set("interpolation", [1] * len(frames))  # LINEAR: motion is dense already
    fc.update()
    return fc


def set_scene_timing(scene, frames, fps):
    """Frame range 1..frames and the scene rate `fps` (fractional rates via fps_base)."""
    scene.frame_start = 1
    scene.frame_end = max(1, int(frames))
    ifps = max(1, int(round(fps)))
    scene.render.fps = ifps
    scene.render.fps_base = ifps / float(fps)


def clip_to_armatures(pi, clip, collection_name, name_prefix="PhysiInter"):
    """Build one armature per person of `clip` in a new collection; set the scene timing.
    Returns (collection, [objects])."""
    pos = clip.positions()
    rot = clip.rotations()
    fps = clip.fps
    from_sk = pi.skeleton
    offsets = from_sk.rest_offsets(pos[0, 0], rot[0, 0])
    scene = bpy.context.scene
    coll = bpy.data.collections.new(collection_name)
    scene.collection.children.link(coll)
    objs = []
    for p in range(pos.shape[0]):
        letter = chr(ord("A") + p) if p < 26 else str(p)
        obj = build_armature(f"{name_prefix}_{letter}", coll, pi.JOINT_NAMES, pi.PARENTS,
                             offsets, pos[p, :, 0, :], rot[p], fps)
        obj["physiinter_person"] = p
        objs.append(obj)
    set_scene_timing(scene, pos.shape[1], fps)
    return coll, objs


def action_frame_range(obj, scene):
    """The frames to export for `obj`: its action's range, else the scene's."""
    ad = obj.animation_data
    if ad and ad.action:
        a, b = ad.action.frame_range
        return int(math.floor(a)), int(math.ceil(b))
    return scene.frame_start, scene.frame_end


def export_bvh(obj, path, frame_start, frame_end):
    """Write `obj`'s evaluated animation as BVH in library space (Y up; the object's own
    transform applied), frames `frame_start..frame_end` at the scene rate: one ROOT per
    armature, offsets from the rest bone heads, rotations as ZYX Euler channels. Works for
    any armature (the library's joint maps recognise the skeleton by its joint names)."""
    scene = bpy.context.scene
    bones = obj.data.bones
    roots = [b for b in bones if b.parent is None]
    if not roots:
        raise ValueError(f"armature {obj.name} has no bones")
    root = max(roots, key=lambda b: len(b.children_recursive))
    order = []  # depth-first, children in armature order: the order of the channels

    def walk(b):
        order.append(b)
        for c in b.children:
            walk(c)

    walk(root)
    # armature space -> library space (Y up), with the object's transform
    A = Y_UP_TO_Z_UP.inverted() @ obj.matrix_world
    A_lin = A.to_3x3()
    A_rot = A_lin.normalized()
    rest_rot = {b.name: b.matrix_local.to_3x3().normalized() for b in order}

    lines = ["HIERARCHY"]

    def write(b, depth):
        ind = "\t" * depth
        off = A_lin @ (b.head_local - b.parent.head_local) if b.parent else Vector((0.0, 0.0, 0.0))
        lines.append(f"{ind}{'ROOT' if b.parent is None else 'JOINT'} {b.name}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}\tOFFSET {off.x:.6f} {off.y:.6f} {off.z:.6f}")
        if b.parent is None:
            lines.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation")
        else:
            lines.append(f"{ind}\tCHANNELS 3 Zrotation Yrotation Xrotation")
        kids = list(b.children)
        for c in kids:
            write(c, depth + 1)
        if not kids:
            tail = A_lin @ (b.tail_local - b.head_local)
            lines.append(f"{ind}\tEnd Site")
            lines.append(f"{ind}\t{{")
            lines.append(f"{ind}\t\tOFFSET {tail.x:.6f} {tail.y:.6f} {tail.z:.6f}")
            lines.append(f"{ind}\t}}")
        lines.append(f"{ind}}}")

    write(root, 0)
    n = frame_end - frame_start + 1
    fps = scene.render.fps / scene.render.fps_base
    lines += ["MOTION", f"Frames: {n}", f"Frame Time: {1.0 / fps:.8f}"]
    prev_frame = scene.frame_current
    A_rot_inv = A_rot.inverted()
    try:
        for f in range(frame_start, frame_end + 1):
            scene.frame_set(f)
            glob = {}
            vals = []
            for b in order:
                pb = obj.pose.bones[b.name]
                # global rotation relative to the rest pose, in library space
                d = A_rot @ (pb.matrix.to_3x3().normalized() @ rest_rot[b.name].inverted()) @ A_rot_inv
                glob[b.name] = d
                local = d if b.parent is None else glob[b.parent.name].inverted() @ d
                e = local.to_euler("XYZ")  # matrix = Rz Ry Rx, i.e. channels Z Y X
                if b.parent is None:
                    t = A @ pb.head
                    vals += [t.x, t.y, t.z]
                vals += [math.degrees(e.z), math.degrees(e.y), math.degrees(e.x)]
            lines.append(" ".join(f"{v:.6f}" for v in vals))
    finally:
        scene.frame_set(prev_frame)
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(lines) + "\n")
    return path


def is_standard(obj, joint_names):
    """Whether `obj` is an armature on the standard skeleton (bone names match)."""
    return obj.type == "ARMATURE" and set(b.name for b in obj.data.bones) == set(joint_names)


def apply_person_to_armature(obj, joint_names, parents, root, local_q, action_name):
    """Key a new action `action_name` on an existing standard armature `obj` (keeps the old
    action with a fake user). Returns the action."""
    arm = obj.data
    # Rest orientation and head of each bone in armature (= library) space; pose basis
    # rotation = M^-1 L M (M: bone rest rotation, L: the library's local rotation).
    old = obj.animation_data.action if obj.animation_data else None
    if old is not None:
        old.use_fake_user = True
        obj["physiinter_source_action"] = old.name
    rest_q = [arm.bones[jn].matrix_local.to_quaternion() for jn in joint_names]
    rest_head = [Vector(arm.bones[jn].head_local) for jn in joint_names]
    frames = local_q.shape[0]
    act = bpy.data.actions.new(action_name)
    obj.animation_data_create()
    obj.animation_data.action = act
    fr = np.arange(1, frames + 1, dtype=np.float64)
    for j, jn in enumerate(joint_names):
        m = rest_q[j]
        mi = m.inverted()
        vals = np.empty((frames, 4))
        prev = None
        for f in range(frames):
            x, y, z, w = (float(v) for v in local_q[f, j])
            q = mi @ Quaternion((w, x, y, z)) @ m
            if prev is not None and prev.dot(q) < 0.0:
                q.negate()
            prev = q
            vals[f] = (q.w, q.x, q.y, q.z)
        for i in range(4):
            _key(act, f'pose.bones["{jn}"].rotation_quaternion', i, jn, fr, vals[:, i])
        obj.pose.bones[jn].rotation_mode = "QUATERNION"
        if parents[j] < 0:
            mi3 = mi.to_matrix()
            locs = np.array([tuple(mi3 @ (Vector(root[f]) - rest_head[j])) for f in range(frames)])
            for i in range(3):
                _key(act, f'pose.bones["{jn}"].location', i, jn, fr, locs[:, i])
    return act


def temp_dir():
    """A fresh temporary folder."""
    import tempfile
    return tempfile.mkdtemp(prefix="physiinter_")


def remove_dir(d):
    """Remove a temporary folder (best effort)."""
    import shutil
    shutil.rmtree(d, ignore_errors=True)


def bvh_paths_for(objs, d):
    """Export each armature in `objs` to `d`; returns the file paths."""
    scene = bpy.context.scene
    out = []
    for i, o in enumerate(objs):
        a, b = action_frame_range(o, scene)
        out.append(export_bvh(o, os.path.join(d, f"person_{i}.bvh"), a, b))
    return out
