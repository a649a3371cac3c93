"""The add-on's settings and sidebar: scene properties (prompt, seconds, seed, physics,
progress), the add-on preferences (model and runtime paths), and the View3D panel."""

import bpy
from bpy.props import BoolProperty, FloatProperty, IntProperty, PointerProperty, StringProperty


class PhysiInterSettings(bpy.types.PropertyGroup):
    prompt: StringProperty(name="Prompt", default="two people shake hands",
                           description="What the two people do")
    seconds: FloatProperty(name="Seconds", default=4.0, min=0.5, max=20.0,
                           description="Length of the clip")
    seed: IntProperty(name="Seed", default=0, min=0, description="Noise seed (same seed, same clip)")
    physics: BoolProperty(name="Physics", default=True,
                          description="Run the physical mapping on the generated motion")
    running: BoolProperty(name="Running", default=False, options={"SKIP_SAVE"})
    progress: FloatProperty(name="Progress", default=0.0, min=0.0, max=1.0, subtype="FACTOR",
                            options={"SKIP_SAVE"})
    status: StringProperty(name="Status", default="", options={"SKIP_SAVE"})
    last_collection: StringProperty(name="Last result", default="")


class PhysiInterPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    model_dir: StringProperty(name="Model bundle", subtype="DIR_PATH", default="",
                              description="Model bundle folder (empty: the bundled default model)")
    ort_library: StringProperty(name="ONNX Runtime library", subtype="FILE_PATH", default="",
                                description="libonnxruntime (empty: the bundled one)")

    def draw(self, context):
        self.layout.prop(self, "model_dir")
        self.layout.prop(self, "ort_library")


class PHYSIINTER_PT_panel(bpy.types.Panel):
    bl_label = "PhysiInter"
    bl_idname = "PHYSIINTER_PT_panel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "PhysiInter"

    def draw(self, context):
        s = context.scene.physiinter
        col = self.layout.column()
        col.prop(s, "prompt", text="")
        row = col.row(align=True)
        row.prop(s, "seconds")
        row.prop(s, "seed")
        col.prop(s, "physics")
        if s.running:
            sub = col.row()
            sub.enabled = False
            sub.prop(s, "progress", slider=True, text=s.status or "Generating")
            col.operator("physiinter.cancel", icon="CANCEL")
        else:
            col.operator("physiinter.generate", icon="PLAY")
        if s.status and not s.running:
            col.label(text=s.status, icon="ERROR" if s.status.startswith("Error") else "INFO")
        col.separator()
        col.operator("physiinter.make_physical", icon="PHYSICS")


CLASSES_BEFORE = [PhysiInterSettings, PhysiInterPreferences]
CLASSES_AFTER = [PHYSIINTER_PT_panel]


def register_props():
    bpy.types.Scene.physiinter = PointerProperty(type=PhysiInterSettings)


def unregister_props():
    del bpy.types.Scene.physiinter
