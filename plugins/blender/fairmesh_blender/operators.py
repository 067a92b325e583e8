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


# ------------------------------------------------------------------ denoise

_BOUNDARY_ITEMS = [
    ("fixed", "Fixed", "Boundary vertices do not move"),
    ("free", "Free", "Boundary vertices are smoothed like interior ones (the boundary shrinks)"),
    ("smooth", "Smooth", "Boundaries are smoothed as curves"),
]
_SWITCH_ITEMS = [
    ("auto", "Auto", "On when sharp creases were found (CAD-like meshes)"),
    ("on", "On", ""),
    ("off", "Off", ""),
]


class FAIRMESH_OT_denoise(_Operator, bpy.types.Operator):
    """Remove noise with one global least-squares solve: no shrinkage, sharp
    creases and corners kept; shape keys are denoised with the same
    factorization"""

    bl_idname = "fairmesh.denoise"
    bl_label = "Denoise"
    stage = "denoise"

    strength: bpy.props.FloatProperty(
        name="Strength", description="0 barely smooths, 1 smooths strongly", default=0.5,
        min=0.0, max=1.0)
    boundary: bpy.props.EnumProperty(name="Boundary", items=_BOUNDARY_ITEMS, default="fixed")
    features: bpy.props.BoolProperty(
        name="Keep Sharp Features", description="Detect creases and corners and keep them",
        default=True)
    feature_angle: bpy.props.FloatProperty(
        name="Feature Angle", description="Dihedral angle from which an edge is a crease",
        default=35.0, min=1.0, max=179.0, subtype="NONE")
    normal_guided: bpy.props.EnumProperty(
        name="Normal-Guided Pass", items=_SWITCH_ITEMS, default="auto",
        description="Second pass aligning faces with filtered normals (flat regions, creases)")

    def run(self, context, obj):
        d = bridge.read_mesh(obj, with_uvs=False, lock_unselected=self.only_selected)
        if d.vertex_count == 0:
            return "empty mesh"
        r = fmlib.denoise(
            d.fm, progress=self.progress(context), strength=self.strength,
            boundary=fmlib.BOUNDARY_MODES[self.boundary],
            features=fmlib.SWITCH["auto"] if self.features else fmlib.SWITCH["off"],
            feature_angle=self.feature_angle, normal_guided=fmlib.SWITCH[self.normal_guided])
        bridge.write_positions(obj, d)
        text = "denoised %d vertices (lambda %.3g, %d crease edges, %d corners, %d shapes)" % (
            d.vertex_count, r.lambda_, r.crease_edges, r.corners, r.shapes)
        if r.closed and r.volume_before:
            text += ", volume %+.3f%%" % (100.0 * (r.volume_after / r.volume_before - 1.0))
        return text


# ------------------------------------------------------------------ improve


class _ImproveProps:
    fidelity: bpy.props.FloatProperty(
        name="Fidelity", description="Pull toward the input positions (smaller: more regular "
        "triangles, more sliding)", default=0.1, min=0.001, soft_max=2.0)
    density: bpy.props.FloatProperty(
        name="Keep Density", description="0: equal edge lengths everywhere; 1: keep the input's "
        "vertex density (denser where curved)", default=1.0, min=0.0, max=1.0)
    feature_angle: bpy.props.FloatProperty(
        name="Crease Angle", description="Edges sharper than this are creases vertices slide "
        "along (0: none)", default=45.0, min=0.0, max=180.0)
    lock_border: bpy.props.BoolProperty(
        name="Lock Boundary", description="Pin open boundaries (off: they slide along "
        "themselves)", default=True)

    def improve_options(self):
        return dict(fidelity=self.fidelity, density=self.density,
                    feature_angle=self.feature_angle, lock_border=int(self.lock_border))


class FAIRMESH_OT_improve(_ImproveProps, _Operator, bpy.types.Operator):
    """Make triangles regular with one global solve while staying on the
    surface: boundaries, creases, UV seams and material borders are curves
    their vertices slide along; UVs and shape keys follow the surface"""

    bl_idname = "fairmesh.improve"
    bl_label = "Improve Triangles"
    stage = "improve"

    def run(self, context, obj):
        d = bridge.read_mesh(obj, lock_unselected=self.only_selected, face_groups=True)
        if d.vertex_count == 0:
            return "empty mesh"
        r = fmlib.improve(d.fm, None, progress=self.progress(context), **self.improve_options())
        bridge.write_positions(obj, d)
        bridge.write_uvs(obj, d)
        return "improved %d vertices (moved mean %.3g max %.3g, %d sliding on curves, %d pinned)" % (
            d.vertex_count, r.displacement_mean, r.displacement_max, r.curve_vertices, r.pinned)


class FAIRMESH_OT_simplify(_ImproveProps, _Operator, bpy.types.Operator):
    """Simplify (quadric edge collapse, UV seams and material borders kept),
    then improve the triangles against the original surface. Vertex groups,
    shape keys, UV maps, attributes and materials are carried over"""

    bl_idname = "fairmesh.simplify"
    bl_label = "Simplify + Improve"
    stage = "simplify"

    ratio: bpy.props.FloatProperty(
        name="Ratio", description="Share of the faces to keep", default=0.5, min=0.001, max=1.0)
    preserve_seams: bpy.props.BoolProperty(
        name="Keep Seams", description="Never collapse across UV seams and material borders",
        default=True)
    improve: bpy.props.BoolProperty(
        name="Improve", description="Improve the triangles after simplifying", default=True)

    def run(self, context, obj):
        if self.improve and not fmlib.has_stage("improve"):
            raise fmlib.FairmeshError(7, "this library has no improve stage")
        d = bridge.read_mesh(obj, lock_unselected=self.only_selected, face_groups=True)
        if d.vertex_count == 0:
            return "empty mesh"
        before = len(obj.data.polygons)
        dense = d.fm.clone() if self.improve else None
        r = fmlib.simplify(d.fm, progress=self.progress(context), ratio=self.ratio,
                           lock_border=int(self.lock_border),
                           preserve_seams=int(self.preserve_seams))
        text = "simplified %d -> %d faces (Hausdorff %.3g%% of the size)" % (
            before, r.output_faces, 100.0 * max(r.hausdorff_relative, 0.0))
        if self.improve:
            ir = fmlib.improve(d.fm, dense, progress=self.progress(context),
                               **self.improve_options())
            text += ", improved (moved mean %.3g)" % ir.displacement_mean
        bridge.rebuild_mesh(obj, d)
        return text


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


OPERATORS = [FAIRMESH_OT_denoise, FAIRMESH_OT_improve, FAIRMESH_OT_simplify, FAIRMESH_OT_fair]
