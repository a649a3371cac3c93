"""The add-on's operators: Generate (a library worker thread; progress polled and the result
applied on the main thread by a bpy.app.timers callback), Cancel, and Make physical."""

import bpy

from . import armature, native

# The running generation: at most one per session (main thread only).
_state = {"job": None, "prompt": "", "physics": False}
POLL_INTERVAL = 0.1


def _props(context=None):
    return (context or bpy.context).scene.physiinter


def _redraw():
    wm = bpy.context.window_manager
    for win in getattr(wm, "windows", []):
        for area in win.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


def poll_job():
    """The timer callback: update progress; when the job is done, apply its clip on the main
    thread. Returns the next interval, or None when there is nothing left to do."""
    job = _state["job"]
    if job is None:
        return None
    props = _props()
    try:
        prog, finished = job.poll()
    except Exception as e:  # the job handle failed: stop polling, show the error
        _finish(props, f"Error: {e}")
        return None
    props.progress = prog.fraction
    props.status = f"{prog.stage} {prog.step}/{prog.total_steps}" if prog.total_steps else prog.stage
    _redraw()
    if not finished:
        return POLL_INTERVAL
    pi = native.physiinter()
    try:
        clip = job.take()
    except pi.CancelledError:
        _finish(props, "Cancelled")
        return None
    except pi.PhysiInterError as e:
        _finish(props, f"Error: {e.message}")
        return None
    try:
        name = "PhysiInter: " + (_state["prompt"][:40] or "clip")
        coll, objs = armature.clip_to_armatures(pi, clip, name)
        props.last_collection = coll.name
        _finish(props, f"Done: {len(objs)} armatures, {clip.frames} frames at {clip.fps:g} fps")
    except Exception as e:  # applying failed: report in the panel, never a traceback
        _finish(props, f"Error: {e}")
    finally:
        clip.close()
    return None


def _finish(props, status):
    job = _state["job"]
    _state["job"] = None
    if job is not None:
        job.close()
    props.running = False
    props.status = status
    props.progress = 1.0 if status.startswith("Done") else props.progress
    _redraw()
    print("PhysiInter:", status)


def shutdown():
    """Cancel and release a running job (add-on disable)."""
    job = _state["job"]
    _state["job"] = None
    if job is not None:
        try:
            job.cancel()
        finally:
            job.close()
    if bpy.app.timers.is_registered(poll_job):
        bpy.app.timers.unregister(poll_job)


class PHYSIINTER_OT_generate(bpy.types.Operator):
    """Generate a two-person interaction from the prompt (runs in the background)"""

    bl_idname = "physiinter.generate"
    bl_label = "Generate"
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        return _state["job"] is None

    def execute(self, context):
        props = _props(context)
        prompt = props.prompt.strip()
        if not prompt:
            self.report({"ERROR"}, "PhysiInter: enter a prompt first")
            return {"CANCELLED"}
        try:
            gen = native.generator()
            job = gen.submit(prompt, seconds=float(props.seconds), seed=int(props.seed),
                             physics=bool(props.physics))
        except Exception as e:
            self.report({"ERROR"}, f"PhysiInter: {getattr(e, 'message', e)}")
            props.status = f"Error: {getattr(e, 'message', e)}"
            return {"CANCELLED"}
        _state.update(job=job, prompt=prompt, physics=bool(props.physics))
        props.running = True
        props.progress = 0.0
        props.status = "queued"
        if not bpy.app.timers.is_registered(poll_job):
            bpy.app.timers.register(poll_job, first_interval=POLL_INTERVAL)
        self.report({"INFO"}, f"PhysiInter: generating \"{prompt}\"")
        return {"FINISHED"}


class PHYSIINTER_OT_cancel(bpy.types.Operator):
    """Cancel the running generation"""

    bl_idname = "physiinter.cancel"
    bl_label = "Cancel"

    @classmethod
    def poll(cls, context):
        return _state["job"] is not None

    def execute(self, context):
        try:
            _state["job"].cancel()
        except Exception as e:
            self.report({"ERROR"}, f"PhysiInter: {e}")
            return {"CANCELLED"}
        _props(context).status = "cancelling"
        return {"FINISHED"}


def map_armatures(context, objs):
    """Run physical mapping on `objs` (armatures, one person each, one world frame) and write
    the result: a new action on standard-skeleton armatures, a new standard armature for
    others. Returns (objects written, report dict)."""
    pi = native.physiinter()
    if not hasattr(pi, "map_clip"):
        raise RuntimeError("physical mapping is not available: this physiinter build has no "
                           "tracker C ABI (physiinter_map_clip) yet")
    d = armature.temp_dir()
    try:
        paths = armature.bvh_paths_for(objs, d)
        fps = context.scene.render.fps / context.scene.render.fps_base
        with pi.Clip.load_bvh(paths, fps_override=fps, target_fps=None) as src:
            mapped, report = pi.map_clip(src)
    finally:
        armature.remove_dir(d)
    with mapped:
        pos, rot = mapped.positions(), mapped.rotations()
        out = []
        new_coll = None
        offsets = pi.skeleton.rest_offsets(pos[0, 0], rot[0, 0])
        for p, obj in enumerate(objs):
            if armature.is_standard(obj, pi.JOINT_NAMES):
                armature.apply_person_to_armature(obj, pi.JOINT_NAMES, pi.PARENTS, pos[p, :, 0, :],
                                                  rot[p], obj.name + "_physical")
                out.append(obj)
            else:
                if new_coll is None:
                    new_coll = bpy.data.collections.new("PhysiInter: physical")
                    context.scene.collection.children.link(new_coll)
                o = armature.build_armature(obj.name + "_physical", new_coll, pi.JOINT_NAMES,
                                            pi.PARENTS, offsets, pos[p, :, 0, :], rot[p], mapped.fps)
                o["physiinter_source"] = obj.name
                out.append(o)
        armature.set_scene_timing(context.scene, mapped.frames, mapped.fps)
    return out, report


class PHYSIINTER_OT_make_physical(bpy.types.Operator):
    """Run physical mapping on the selected armatures' animation (one person each) and write
    the corrected motion as new actions"""

    bl_idname = "physiinter.make_physical"
    bl_label = "Make physical"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return any(o.type == "ARMATURE" for o in context.selected_objects)

    def execute(self, context):
        objs = sorted((o for o in context.selected_objects if o.type == "ARMATURE"),
                      key=lambda o: (o.get("physiinter_person", 0), o.name))
        if not objs:
            self.report({"ERROR"}, "PhysiInter: select one armature per person")
            return {"CANCELLED"}
        if context.object and context.object.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        try:
            out, report = map_armatures(context, objs)
        except Exception as e:
            self.report({"ERROR"}, f"PhysiInter: {getattr(e, 'message', e)}")
            return {"CANCELLED"}
        after = report.get("after", {}) if isinstance(report, dict) else {}
        self.report({"INFO"}, "PhysiInter: made physical: " + ", ".join(o.name for o in out)
                    + (f" (penetration {after.get('penetration_mm', 0):.1f} mm)" if after else ""))
        return {"FINISHED"}


CLASSES = [PHYSIINTER_OT_generate, PHYSIINTER_OT_cancel, PHYSIINTER_OT_make_physical]
