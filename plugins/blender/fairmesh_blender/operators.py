# The operators. Each works on the active mesh object, in object or edit mode
# (edit mode is left for the duration and restored), supports undo and the redo
# panel, and with "Only Selected" pins the unselected vertices.

import time

import bpy
import numpy as np

from . import bridge, fmlib


def _load_library(context):
    prefs = context.preferences.addons.get(__package__)
    path = None
    if prefs is not None and prefs.preferences.library_path:
        path = bpy.path.abspath(prefs.preferences.library_path)
    return fmlib.load(path)


class _Operator:
    """Shared behaviour: poll, library loading, mode switching, error reports."""

    bl_options = {"REGISTER", "UNDO"}
    stage = None  # capability name required from the library

    only_selected: bpy.props.BoolProperty(
        name="Only Selected",
        description="Move only the selected vertices (the unselected ones are pinned)",
        default=False,
    )

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH"

    def execute(self, context):
        obj = context.active_object
        try:
            _load_library(context)
        except OSError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if self.stage and not fmlib.has_stage(self.stage):
            self.report({"ERROR"}, "fairmesh: this libfairmesh_c (%s) has no '%s' stage" %
                        (fmlib.library_path(), self.stage))
            return {"CANCELLED"}
        was_edit = obj.mode == "EDIT"
        if was_edit:
            bpy.ops.object.mode_set(mode="OBJECT")
        t0 = time.perf_counter()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            message = self.run(context, obj)
        except fmlib.FairmeshError as e:
            self.report({"ERROR"}, "fairmesh: %s" % e)
            return {"CANCELLED"}
        finally:
            wm.progress_end()
            if was_edit:
                bpy.ops.object.mode_set(mode="EDIT")
        if message:
            self.report({"INFO"}, "fairmesh: %s (%.2f s)" % (message, time.perf_counter() - t0))
        return {"FINISHED"}

    def progress(self, context):
        wm = context.window_manager

        def update(phase, fraction):
            wm.progress_update(int(100 * fraction))
            return False

        return update


# ------------------------------------------------------------------ fair


class FAIRMESH_OT_fair(_Operator, bpy.types.Operator):
    """Global least-squares fairing: one sparse solve of the Laplacian with face
    barycenter fidelity (smaller fidelity = smoother); with Only Selected the
    selection is filled with the fairest surface through the fixed rest"""

    bl_idname = "fairmesh.fair"
    bl_label = "Fair"
    stage = "optimizer"

    weights: bpy.props.EnumProperty(
        name="Weights",
        items=[("uniform", "Uniform", "Umbrella weights: regular triangles, robust"),
               ("cotangent", "Cotangent", "Geometry-aware weights: little tangential drift")],
        default="uniform",
    )
    fidelity: bpy.props.FloatProperty(
        name="Fidelity",
        description="Weight of the face barycenter rows keeping the shape (0 = pure fairing, "
                    "held by the pinned vertices only)",
        default=0.3, min=0.0, soft_max=2.0,
    )
    keep_boundary: bpy.props.BoolProperty(
        name="Keep Boundary", description="Pin the vertices of open boundaries", default=True)

    def run(self, context, obj):
        d = bridge.read_mesh(obj, with_uvs=False)
        nv = d.vertex_count
        if nv == 0:
            return "empty mesh"
        p = fmlib.Problem(nv)
        p.set_laplacian(d.fm, self.weights)
        if self.fidelity > 0:
            p.add_mesh_face_constraints(d.fm, self.fidelity)
        pinned = np.zeros(nv, bool)
        if self.only_selected:
            pinned |= ~d.selected
        if self.keep_boundary:
            pinned |= _boundary_vertices(obj.data)
        if pinned.any():
            p.add_pins(np.nonzero(pinned)[0])
        p.set_free_components(anchor=True)
        # The base and every shape key with one factorization.
        refs = [d.positions] + [d.fm.shape(i) for i in range(len(d.shape_names))]
        out, reports = p.solve_batch(refs, progress=self.progress(context))
        # shape keys are faired like the base (re-solved, not just displaced)
        bridge.write_positions(obj, d, positions=out[0], shapes=list(out[1:]))
        report = p.report()
        moved = float(np.abs(out[0] - d.positions).max())
        return "faired %d vertices (%d pinned, %d shapes), max move %.4g, residual %.1e" % (
            nv, int(pinned.sum()), len(d.shape_names), moved, reports[0].residual)


def _boundary_vertices(me):
    """Vertices on edges used by exactly one face."""
    nv = len(me.vertices)
    ne = len(me.edges)
    if ne == 0:
        return np.zeros(nv, bool)
    ev = np.empty(ne * 2, np.int32)
    me.edges.foreach_get("vertices", ev)
    nl = len(me.loops)
    le = np.empty(nl, np.int32)
    me.loops.foreach_get("edge_index", le)
    use = np.bincount(le, minlength=ne)
    mask = np.zeros(nv, bool)
    b = ev.reshape(-1, 2)[use == 1]
    mask[b.reshape(-1)] = True
    return mask


OPERATORS = [FAIRMESH_OT_fair]
