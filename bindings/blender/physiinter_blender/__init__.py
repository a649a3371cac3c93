"""PhysiInter Blender add-on: generate two-person interactions from text into armatures on the
standard skeleton, and make selected armatures' animation physically valid (sidebar > PhysiInter)."""

bl_info = {
    "name": "PhysiInter",
    "author": "PhysiInter developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > PhysiInter",
    "description": "Text-driven two-person motion generation and physical mapping",
    "category": "Animation",
    "doc_url": "",
    "support": "COMMUNITY",
}

if "bpy" in locals():  # add-on reload
    import importlib

    from . import armature, native, ops, ui

    for _m in (native, armature, ops, ui):
        importlib.reload(_m)
else:
    from . import armature, native, ops, ui  # noqa: F401

import bpy

_classes = ui.CLASSES_BEFORE + ops.CLASSES + ui.CLASSES_AFTER


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    ui.register_props()


def unregister():
    ops.shutdown()
    ui.unregister_props()
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
    native.reset()
