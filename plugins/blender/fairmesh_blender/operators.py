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


# The stage report of the last typed operator run (a dict: operator, target,
# report), for scripts and tests (the redo panel shows the message only).
LAST_RESULT = {}


class OperatorError(Exception):
    """A problem with the operator's input (reported, the operator cancels)."""


class _Operator:
    """Shared behaviour: poll, library loading, mode switching, error reports."""

    bl_options = {"REGISTER", "UNDO"}
    stage = None  # capability name required from the library
    only_selected = False  # operators that can respect the selection declare the property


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
        for stage in (self.stage,) + tuple(getattr(self, "more_stages", ())):
            if stage and not fmlib.has_stage(stage):
                self.report({"ERROR"}, "fairmesh: this libfairmesh_c (%s) has no '%s' stage" %
                            (fmlib.library_path(), stage))
                return {"CANCELLED"}
        was_edit = obj.mode == "EDIT"
        if was_edit:
            bpy.ops.object.mode_set(mode="OBJECT")
        t0 = time.perf_counter()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            message = self.run(context, obj)
        except (fmlib.FairmeshError, OperatorError) as e:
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


_ONLY_SELECTED = bpy.props.BoolProperty(
    name="Only Selected",
    description="Move only the selected vertices (the unselected ones are pinned)",
    default=False,
)


class FAIRMESH_OT_fair(_Operator, bpy.types.Operator):
    """Global least-squares fairing: one sparse solve of the Laplacian with face
    barycenter fidelity (smaller fidelity = smoother); with Only Selected the
    selection is filled with the fairest surface through the fixed rest"""

    bl_idname = "fairmesh.fair"
    bl_label = "Fair"
    stage = "optimizer"

    only_selected: _ONLY_SELECTED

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


def _write_back(obj, d, connectivity_before, faces_before):
    """The stage result of d.fm into obj: rebuilt after a connectivity change,
    else positions and UVs; returns what changed, as text."""
    if d.fm.info().connectivity_changes != connectivity_before:
        bridge.rebuild_mesh(obj, d)
        return "%d -> %d faces" % (faces_before, len(obj.data.polygons))
    bridge.write_positions(obj, d)
    bridge.write_uvs(obj, d)
    moved = float(np.abs(d.fm.positions() - d.positions).max())
    return "%d vertices, max move %.4g" % (d.vertex_count, moved)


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
        report = run_stage_typed(d.fm, self.stage, self.stage_options(), self.progress(context))
        text = "%s: %s" % (self.stage, _write_back(obj, d, before, nf0))
        metrics = report.get("metrics", {})
        if metrics:
            text += " (" + ", ".join("%s %.4g" % (k, v) for k, v in list(metrics.items())[:4]
                                     if isinstance(v, (int, float))) + ")"
        return text


# Stages with a typed C call: the generated operators use it (same stage, same
# results; option names are the struct members). Options without a member
# (subdivide's glTF-only "creases") keep their default.
_TYPED_CALLS = {
    "denoise": ("denoise", "DenoiseOptions"),
    "simplify": ("simplify", "SimplifyOptions"),
    "improve": ("improve", "ImproveOptions"),
    "subdivide": ("subdivide", "SubdivideOptions"),
}


def run_stage_typed(fm, stage, options, progress):
    """The stage through its typed call when the library has one, else fm_run_stage."""
    if stage in _TYPED_CALLS and fmlib.has_typed():
        fn, cls = _TYPED_CALLS[stage]
        members = {n for n, _ in getattr(fmlib, cls)._fields_}
        typed = {k: v for k, v in options.items() if k in members}
        if len(typed) == len(options) or all(
                options[k] == d for k, d in _defaults(stage).items() if k not in members):
            return getattr(fmlib, fn)(fm, progress=progress, **typed)
    return fmlib.run_stage(fm, stage, progress=progress, **options)


_DEFAULTS = {}


def _defaults(stage):
    """Registered defaults of a stage as Python values (bool, int, float, str)."""
    if stage not in _DEFAULTS:
        out = {}
        for s in fmlib.stages():
            if s["name"] != stage:
                continue
            for o in s["options"]:
                d = o["default"]
                if o["type"] == "boolean":
                    d = d in ("true", "1", "yes", "on")
                elif o["type"] == "integer":
                    d = int(d)
                elif o["type"] == "number":
                    d = float(d)
                out[o["name"]] = d
        _DEFAULTS[stage] = out
    return _DEFAULTS[stage]


def make_stage_operator(stage):
    """An operator class for one stage dict of fmlib.stages()."""
    name = stage["name"]
    annotations = {"only_selected": _ONLY_SELECTED}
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
        "stage_option_names": tuple(k for k in annotations if k != "only_selected"),
        "changes_connectivity": stage["changes_connectivity"],
    })
    return cls


# ------------------------------------------------------------------ typed operators
#
# Operators built on the typed C calls, made at registration like the stage
# operators (their properties take the registered defaults, ranges and help):
# Simplify + Improve (fm_simplify_improve: one call, one undo step) and Fit
# Cage to Target (fm_fit with a target mesh object, or a file), which replaces
# the generated "fit" operator.


def _option(stages, stage, name):
    for s in stages:
        if s["name"] == stage:
            for o in s["options"]:
                if o["name"] == name:
                    return o
    raise KeyError("%s has no option %s" % (stage, name))


def _plain(value):
    """Blender floats are single precision: the shortest text that round-trips."""
    return float("%.7g" % value) if isinstance(value, float) else value


# The simplifier's quality setting, as `fairmesh simplify --quality`
# (tools/fairmesh/cmd_simplify.cpp): guards, error-bounded flips, crease
# refinement and remeshing.
QUALITY = {"min_angle": 15.0, "max_valence": 8, "flip_angle": 30.0, "flip_error_growth": 1.0,
           "crease_refine": True, "remesh_iterations": 5}


class _SimplifyImproveOperator(_Operator):
    """Simplify the mesh (quadric edge collapses), then improve its triangles by one global
    solve bounded against the mesh before simplification: one operation, one undo step"""

    stage = "simplify"
    more_stages = ("improve",)
    simplify_names = ()
    improve_names = ()

    def run(self, context, obj):
        d = bridge.read_mesh(obj, face_groups=True)
        if d.vertex_count == 0:
            return "empty mesh"
        nf0 = len(obj.data.polygons)
        simplify = {k: _plain(getattr(self, k)) for k in self.simplify_names}
        if self.quality:
            simplify.update(QUALITY)
        improve = {k: _plain(getattr(self, k)) for k in self.improve_names}
        report = fmlib.simplify_improve(d.fm, simplify=simplify, improve=improve,
                                        progress=self.progress(context))
        LAST_RESULT.clear()
        LAST_RESULT.update(operator=self.bl_idname, report=report)
        bridge.rebuild_mesh(obj, d)
        m = report.get("metrics", {})
        return "simplify+improve: %d -> %d faces, max displacement %.4g, error %.4g" % (
            nf0, len(obj.data.polygons), m.get("displacement_max", 0.0),
            m.get("output_error", 0.0))


def make_simplify_improve_operator(stages):
    simplify_names = ("ratio", "faces", "max_distance", "lock_border", "preserve_seams",
                      "max_normal_deviation")
    improve_names = ("fidelity", "density", "feature_angle", "projection", "max_error_growth",
                     "repair_rounds", "polish")
    annotations = {n: _property(_option(stages, "simplify", n)) for n in simplify_names}
    annotations.update({n: _property(_option(stages, "improve", n)) for n in improve_names})
    annotations["quality"] = bpy.props.BoolProperty(
        name="Quality", default=False,
        description="Rounder triangles at about the same distance: quality guards, "
        "error-bounded flips, crease refinement and remeshing (fairmesh simplify --quality)")
    return type("FAIRMESH_OT_simplify_improve", (_SimplifyImproveOperator, bpy.types.Operator), {
        "__doc__": _SimplifyImproveOperator.__doc__,
        "__annotations__": annotations,
        "bl_idname": "fairmesh.simplify_improve",
        "bl_label": "Simplify + Improve",
        "simplify_names": simplify_names,
        # lock_border is one property for both stages
        "improve_names": improve_names + ("lock_border",),
    })


class _FitOperator(_Operator):
    """Move the vertices of the active mesh, as a subdivision cage, so that its subdivision
    surface fits a target mesh object (its evaluated mesh, in this object's space) or a file"""

    stage = "fit"
    fit_names = ()

    def invoke(self, context, event):
        if not self.target and not self.target_file:
            self.target = _other_selected_mesh(context)
        return self.execute(context)

    def draw(self, context):
        layout = self.layout
        layout.prop_search(self, "target", context.scene, "objects")
        layout.prop(self, "target_file")
        for name in self.fit_names:
            layout.prop(self, name)
        layout.prop(self, "only_selected")

    def run(self, context, obj):
        name = self.target or ("" if self.target_file else _other_selected_mesh(context))
        target = None
        if name:
            tobj = bpy.data.objects.get(name)
            if tobj is None:
                raise OperatorError("no object named '%s' to fit to" % name)
            if tobj.type != "MESH":
                raise OperatorError("the target '%s' is not a mesh object" % name)
            if tobj == obj:
                raise OperatorError("the target '%s' is the cage itself" % name)
            target = bridge.read_evaluated(context, tobj, obj)
            if target is None:
                raise OperatorError("the target '%s' has no faces" % name)
        elif not self.target_file:
            raise OperatorError("Fit needs a target: a mesh object (select it, then the cage "
                                "as the active object) or a target file")
        d = bridge.read_mesh(obj, lock_unselected=self.only_selected, face_groups=True)
        if d.vertex_count == 0:
            return "empty mesh"
        options = {k: _plain(getattr(self, k)) for k in self.fit_names}
        if target is None:
            options["target_file"] = bpy.path.abspath(self.target_file)
        before = d.fm.info().connectivity_changes
        nf0 = len(obj.data.polygons)
        report = fmlib.fit(d.fm, target, progress=self.progress(context), **options)
        LAST_RESULT.clear()
        LAST_RESULT.update(operator=self.bl_idname, target=name or options.get("target_file"),
                           report=report)
        m = report.get("metrics", {})
        if d.fm.info().connectivity_changes != before:
            bridge.rebuild_mesh(obj, d)
            text = "fit: %d -> %d faces" % (nf0, len(obj.data.polygons))
        else:
            bridge.write_positions(obj, d)
            text = "fit: %d cage vertices" % d.vertex_count
        return "%s to %s, rms distance %.4g -> %.4g" % (
            text, "'%s'" % name if name else self.target_file, m.get("rms_before", 0.0),
            m.get("rms_after", 0.0))


def _other_selected_mesh(context):
    """The one selected mesh object besides the active one, or ""."""
    active = context.active_object
    others = [o for o in context.selected_objects if o.type == "MESH" and o != active]
    return others[0].name if len(others) == 1 else ""


def make_fit_operator(stages):
    fit_names = tuple(o["name"] for s in stages if s["name"] == "fit" for o in s["options"]
                      if o["name"] != "target")
    annotations = {n: _property(_option(stages, "fit", n)) for n in fit_names}
    annotations["target"] = bpy.props.StringProperty(
        name="Target",
        description="Mesh object to fit to (its evaluated mesh, modifiers applied, in the cage "
                    "object's space); empty: the other selected mesh object, else Target File")
    annotations["target_file"] = bpy.props.StringProperty(
        name="Target File", subtype="FILE_PATH",
        description=_option(stages, "fit", "target")["help"] + " (used without a Target)")
    annotations["only_selected"] = _ONLY_SELECTED
    return type("FAIRMESH_OT_fit", (_FitOperator, bpy.types.Operator), {
        "__doc__": _FitOperator.__doc__,
        "__annotations__": annotations,
        "bl_idname": "fairmesh.fit",
        "bl_label": "Fit Cage to Target",
        "fit_names": fit_names,
    })


class FAIRMESH_OT_run_pipeline(_Operator, bpy.types.Operator):
    """Run a fairmesh pipeline file (the JSON `fairmesh run PIPELINE.json` reads) on the
    active mesh: its stages in order, as one operation and one undo step"""

    bl_idname = "fairmesh.run_pipeline"
    bl_label = "Run Pipeline"

    filepath: bpy.props.StringProperty(
        name="Pipeline File", subtype="FILE_PATH",
        description='A pipeline file: {"stages": [{"stage": "denoise", "strength": 0.3}, ...]} '
                    "(fairmesh stages lists the stages and their options)")
    filter_glob: bpy.props.StringProperty(default="*.json", options={"HIDDEN"})
    only_selected: _ONLY_SELECTED

    def invoke(self, context, event):
        if not self.filepath:
            context.window_manager.fileselect_add(self)
            return {"RUNNING_MODAL"}
        return self.execute(context)

    def run(self, context, obj):
        if not fmlib.has_pipelines():
            raise OperatorError("this libfairmesh_c (%s) cannot run pipelines" %
                                fmlib.library_path())
        if not self.filepath:
            raise OperatorError("Run Pipeline needs a pipeline file")
        path = bpy.path.abspath(self.filepath)
        try:
            with open(path, "rb") as f:
                text = f.read().decode("utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise OperatorError("cannot read the pipeline file '%s': %s" % (path, e))
        try:  # before reading the mesh: a bad file is reported as the file's
            fmlib.check_pipeline(text)
        except fmlib.FairmeshError as e:
            message = e.message
            if message.startswith("fm_check_pipeline: "):
                message = message[len("fm_check_pipeline: "):]
            raise OperatorError("%s: %s" % (path, message))
        d = bridge.read_mesh(obj, lock_unselected=self.only_selected, face_groups=True)
        if d.vertex_count == 0:
            return "empty mesh"
        before = d.fm.info().connectivity_changes
        nf0 = len(obj.data.polygons)
        report = fmlib.run_pipeline(d.fm, text, progress=self.progress(context))
        LAST_RESULT.clear()
        LAST_RESULT.update(operator=self.bl_idname, target=path, report=report)
        return "%s (%s): %s" % (bpy.path.basename(path), report.get("stage", ""),
                                _write_back(obj, d, before, nf0))


def stage_operators(library_path=None):
    """Operator classes for every stage of the library, plus the typed
    operators when the library has the typed calls (empty when it cannot be
    loaded: the preferences then show why)."""
    try:
        fmlib.load(library_path)
        stages = fmlib.stages()
        names = {s["name"] for s in stages}
        typed = fmlib.has_typed()
        ops = [make_stage_operator(s) for s in stages if not (typed and s["name"] == "fit")]
        if typed and {"simplify", "improve"} <= names:
            ops.append(make_simplify_improve_operator(stages))
        if typed and "fit" in names:
            ops.append(make_fit_operator(stages))
        if fmlib.has_pipelines():
            ops.append(FAIRMESH_OT_run_pipeline)
        return ops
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
