# The operators. Each works on the active mesh object, in object or edit mode
# (edit mode is left for the duration and restored), supports undo and the redo
# panel, and with "Only Selected" locks the unselected vertices (Fair pins them
# in its solve; stages get them as fm_mesh vertex locks, restored exactly).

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


# ------------------------------------------------------------------ stages
#
# One operator per stage of the library's registry (fm_stage_count/...),
# generated when the add-on is registered: denoise, improve, simplify,
# subdivide, ... appear as soon as the loaded libfairmesh_c has them, with the
# stage's own options (names, defaults, ranges, help) in the redo panel. They
# all run through fm_run_stage. Stages that keep connectivity write positions
# (and shape keys, and UVs the stage re-evaluated) back in place; stages that
# change connectivity rebuild the mesh (bridge.rebuild_mesh).


def _title(name):
    return name.replace("_", " ").title()


def _property(option):
    """A bpy property for one fm_option_spec (as a dict from fmlib.stages())."""
    kind, name, help_ = option["type"], _title(option["name"]), option["help"]
    default = option["default"]
    lo, hi = option["min"], option["max"]
    finite = {}
    if kind in ("integer", "number"):
        if lo != float("-inf"):
            finite["min"] = int(lo) if kind == "integer" else lo
        if hi != float("inf"):
            finite["max"] = int(hi) if kind == "integer" else hi
        if kind == "integer":  # Blender's IntProperty is a signed 32-bit int
            int_min, int_max = -2**31, 2**31 - 1
            finite["min"] = max(finite.get("min", int_min), int_min)
            finite["max"] = min(finite.get("max", int_max), int_max)
    if kind == "boolean":
        return bpy.props.BoolProperty(name=name, description=help_,
                                      default=default in ("true", "1", "yes", "on"))
    if kind == "integer":
        return bpy.props.IntProperty(name=name, description=help_, default=int(default),
                                     **finite)
    if kind == "number":
        if option["min_exclusive"] and "min" in finite:
            finite["min"] = finite["min"] + max(1e-6, abs(finite["min"]) * 1e-6)
        return bpy.props.FloatProperty(name=name, description=help_, default=float(default),
                                       precision=4, **finite)
    if kind == "choice":
        items = [(c, _title(c), "") for c in option["choices"]]
        return bpy.props.EnumProperty(name=name, description=help_, items=items, default=default)
    return bpy.props.StringProperty(name=name, description=help_, default=default)


class _StageOperator(_Operator):
    """Runs one registered stage (see make_stage_operator)."""

    stage_option_names = ()  # option names of the stage, in registry order (not "options": Operator has that)
    changes_connectivity = False

    def stage_options(self):
        out = {}
        for name in self.stage_option_names:
            value = getattr(self, name)
            # Blender floats are single precision: send the shortest text that
            # round-trips, not the float32 bit pattern's 17 digits
            out[name] = float("%.7g" % value) if isinstance(value, float) else value
        return out

    def run(self, context, obj):
        d = bridge.read_mesh(obj, lock_unselected=self.only_selected, face_groups=True)
        if d.vertex_count == 0:
            return "empty mesh"
        before = d.fm.info().connectivity_changes
        nf0 = len(obj.data.polygons)
        report = fmlib.run_stage(d.fm, self.stage, progress=self.progress(context),
                                 **self.stage_options())
        if d.fm.info().connectivity_changes != before:
            bridge.rebuild_mesh(obj, d)
            text = "%s: %d -> %d faces" % (self.stage, nf0, len(obj.data.polygons))
        else:
            bridge.write_positions(obj, d)
            bridge.write_uvs(obj, d)
            moved = float(np.abs(d.fm.positions() - d.positions).max())
            text = "%s: %d vertices, max move %.4g" % (self.stage, d.vertex_count, moved)
        metrics = report.get("metrics", {})
        if metrics:
            text += " (" + ", ".join("%s %.4g" % (k, v) for k, v in list(metrics.items())[:4]
                                     if isinstance(v, (int, float))) + ")"
        return text


def make_stage_operator(stage):
    """An operator class for one stage dict of fmlib.stages()."""
    name = stage["name"]
    annotations = {}
    for option in stage["options"]:
        if option["name"] in ("only_selected", "stage", "stage_option_names", "options"):
            continue  # would shadow the operator's own members
        annotations[option["name"]] = _property(option)
    cls = type("FAIRMESH_OT_stage_" + name, (_StageOperator, bpy.types.Operator), {
        "__doc__": stage["summary"] or ("Runs the fairmesh stage " + name),
        "__annotations__": annotations,
        "bl_idname": "fairmesh.stage_" + name,
        "bl_label": _title(name),
        "stage": name,
        "stage_option_names": tuple(annotations),
        "changes_connectivity": stage["changes_connectivity"],
    })
    return cls


def stage_operators(library_path=None):
    """Operator classes for every stage of the library (empty when it cannot
    be loaded: the preferences then show why)."""
    try:
        fmlib.load(library_path)
        return [make_stage_operator(s) for s in fmlib.stages()]
    except (OSError, fmlib.FairmeshError) as e:
        print("fairmesh: no stage operators:", e)
        return []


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


# Operators that do not depend on the library's stage list.
OPERATORS = [FAIRMESH_OT_fair]
