# fairmesh for Blender: global least-squares mesh optimization on the active
# mesh through the fairmesh C API (libfairmesh_c) and ctypes: Fair (the core
# solver), one operator per stage the library provides (denoise, improve,
# simplify, subdivide, ... as they are part of the build), Simplify + Improve
# and Fit Cage to Target (a target mesh object or file).

bl_info = {
    "name": "fairmesh",
    "author": "fairmesh developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Object / Mesh > fairmesh",
    "description": "Non-iterative global mesh optimization: denoise, improve, simplify, "
                   "subdivide, fit cages",
    "doc_url": "",
    "category": "Mesh",
}

if "bpy" in locals():  # script reload (F8 / addon re-enable)
    import importlib

    importlib.reload(fmlib)  # noqa: F821
    importlib.reload(bridge)  # noqa: F821
    importlib.reload(operators)  # noqa: F821
else:
    from . import fmlib, bridge, operators

import bpy


class FAIRMESH_AddonPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    library_path: bpy.props.StringProperty(
        name="Library",
        description="Path of libfairmesh_c.so (empty: the copy bundled with the add-on, then "
                    "$FAIRMESH_C_LIBRARY, then the system library path)",
        subtype="FILE_PATH",
        default="",
    )

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "library_path")
        try:
            fmlib.load(bpy.path.abspath(self.library_path) if self.library_path else None)
            layout.label(text="Loaded %s (fairmesh %s; stages: %s)" % (
                fmlib.library_path(), fmlib.version(), ", ".join(fmlib.capabilities())),
                icon="CHECKMARK")
        except OSError as e:
            layout.label(text=str(e), icon="ERROR")


class FAIRMESH_MT_menu(bpy.types.Menu):
    bl_idname = "FAIRMESH_MT_menu"
    bl_label = "fairmesh"

    def draw(self, context):
        layout = self.layout
        for op in operators.OPERATORS + _STAGE_OPERATORS:
            layout.operator(op.bl_idname)


def _menu(self, context):
    self.layout.menu(FAIRMESH_MT_menu.bl_idname)


_CLASSES = [FAIRMESH_AddonPreferences, FAIRMESH_MT_menu] + list(operators.OPERATORS)
# One operator per stage of the loaded library, made at registration (after
# changing the library path, disable and enable the add-on to refresh them).
_STAGE_OPERATORS = []


def _library_path():
    prefs = bpy.context.preferences.addons.get(__package__)
    if prefs is not None and prefs.preferences.library_path:
        return bpy.path.abspath(prefs.preferences.library_path)
    return None


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    _STAGE_OPERATORS[:] = operators.stage_operators(_library_path())
    for cls in _STAGE_OPERATORS:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_object.append(_menu)
    bpy.types.VIEW3D_MT_edit_mesh.append(_menu)


def unregister():
    bpy.types.VIEW3D_MT_edit_mesh.remove(_menu)
    bpy.types.VIEW3D_MT_object.remove(_menu)
    for cls in reversed(_STAGE_OPERATORS):
        bpy.utils.unregister_class(cls)
    _STAGE_OPERATORS.clear()
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
