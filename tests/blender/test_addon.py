# Headless Blender test of the fairmesh add-on:
#   blender -b --factory-startup --python tests/blender/test_addon.py -- fairmesh_blender.zip
# Installs the zip like a user would, builds a noisy ico sphere with a UV map,
# a vertex group and shape keys, runs Fair and the operator of every stage the
# bundled library has, and checks vertex counts, distances, undo, and that UVs,
# vertex groups, materials and shape keys survive. Exit status: 0 pass, 1 failure, 77 skipped.

import math
import os
import sys
import tempfile
import time
import traceback

import bpy

try:
    import numpy as np
except ImportError:
    print("SKIP: numpy is not available to Blender's Python (apt-get install python3-numpy)")
    sys.exit(77)

ARGS = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if not ARGS:
    print("usage: blender -b --factory-startup --python test_addon.py -- ZIP")
    sys.exit(2)
ZIP = os.path.abspath(ARGS[0])

FAILURES = []
CHECKS = [0]


def check(cond, what):
    CHECKS[0] += 1
    if not cond:
        FAILURES.append(what)
        print("  FAILED:", what)


def near(a, b, tol, what):
    check(abs(a - b) <= tol, "%s: %.9g vs %.9g (tol %g)" % (what, a, b, tol))


# ------------------------------------------------------------------ fixtures


def reset_scene():
    """Removes every object and mesh (reading the factory settings would also
    reset the preferences and so disable the add-on)."""
    if bpy.context.object is not None and bpy.context.object.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    for me in list(bpy.data.meshes):
        bpy.data.meshes.remove(me)


def spherical_uvs(me, co):
    """Per-loop spherical coordinates with a real seam where u wraps (-x side):
    corners of a face straddling the cut get u + 1, so vertices on the cut
    carry two UVs."""
    lv = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", lv)
    p = co[lv]
    u = np.arctan2(p[:, 1], p[:, 0]) / (2 * math.pi) + 0.5
    v = np.arccos(np.clip(p[:, 2] / np.linalg.norm(p, axis=1), -1, 1)) / math.pi
    starts = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_start", starts)
    span = np.maximum.reduceat(u, starts) - np.minimum.reduceat(u, starts)
    face_of_loop = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, len(u))))
    u = np.where((span[face_of_loop] > 0.5) & (u < 0.5), u + 1.0, u)
    return np.stack([u, v], 1)


def uv_span(obj):
    """Largest u extent of a face."""
    me = obj.data
    uv = uvs(obj)
    starts = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_start", starts)
    return float(np.max(np.maximum.reduceat(uv[:, 0], starts) - np.minimum.reduceat(uv[:, 0], starts)))


def min_angle_mean(obj):
    """Mean over triangles of the smallest angle (degrees)."""
    me = obj.data
    V = positions(obj)
    lv = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", lv)
    T = lv.reshape(-1, 3)
    angles = []
    for k in range(3):
        a, b, c = V[T[:, k]], V[T[:, (k + 1) % 3]], V[T[:, (k + 2) % 3]]
        u, w = b - a, c - a
        cos = np.sum(u * w, 1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        angles.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return float(np.mean(np.min(angles, axis=0)))


def add_materials(obj):
    """Two materials: faces with centroid x > 0 use the second."""
    me = obj.data
    for name in ("Left", "Right"):
        me.materials.append(bpy.data.materials.get(name) or bpy.data.materials.new(name))
    c = np.array([p.center.x for p in me.polygons])
    me.polygons.foreach_set("material_index", (c > 0).astype(np.int32))


def noisy_sphere(name="Sphere", subdivisions=5, noise=0.02, seed=7):
    """Ico sphere (radius 1) with radial noise, a UV map, vertex group 'top'
    (weight = z for z > 0) and shape keys 'Inflate' (x1.2) and 'Shift' (+0.1 x)."""
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=subdivisions, radius=1.0)
    obj = bpy.context.active_object
    obj.name = name
    me = obj.data
    n = len(me.vertices)
    co = np.empty(n * 3, np.float32)
    me.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3).astype(np.float64)
    co /= np.linalg.norm(co, axis=1)[:, None]
    rng = np.random.RandomState(seed)
    co *= (1.0 + noise * rng.uniform(-1.0, 1.0, n))[:, None]
    me.vertices.foreach_set("co", co.astype(np.float32).reshape(-1))
    # UV map: spherical coordinates of each corner's vertex
    for uv in list(me.uv_layers):
        me.uv_layers.remove(uv)
    layer = me.uv_layers.new(name="UVMap")
    lv = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", lv)
    layer.data.foreach_set("uv", spherical_uvs(me, co).astype(np.float32).reshape(-1))
    group = obj.vertex_groups.new(name="top")
    for i in range(n):
        if co[i, 2] > 0:
            group.add([i], float(co[i, 2]), "REPLACE")
    obj.shape_key_add(name="Basis", from_mix=False)
    inflate = obj.shape_key_add(name="Inflate", from_mix=False)
    inflate.data.foreach_set("co", (1.2 * co).astype(np.float32).reshape(-1))
    shift = obj.shape_key_add(name="Shift", from_mix=False)
    shift.data.foreach_set("co", (co + [0.1, 0.0, 0.0]).astype(np.float32).reshape(-1))
    me.update()
    return obj


def positions(obj, key=None):
    me = obj.data
    data = me.vertices if key is None else me.shape_keys.key_blocks[key].data
    co = np.empty(len(data) * 3, np.float32)
    data.foreach_get("co", co)
    return co.reshape(-1, 3).astype(np.float64)


def uvs(obj, name="UVMap"):
    me = obj.data
    uv = np.empty(len(me.loops) * 2, np.float32)
    me.uv_layers[name].data.foreach_get("uv", uv)
    return uv.reshape(-1, 2)


def group_weights(obj, name="top"):
    g = obj.vertex_groups[name].index
    w = np.zeros(len(obj.data.vertices))
    for v in obj.data.vertices:
        for e in v.groups:
            if e.group == g:
                w[v.index] = e.weight
    return w


def sphere_error(V):
    return float(np.mean(np.abs(np.linalg.norm(V, axis=1) - 1.0)))


def select_vertices(obj, mask):
    """Selects exactly the vertices in `mask`, with edges and faces whose
    vertices are all selected (as edit mode's vertex select mode would)."""
    me = obj.data
    mask = np.asarray(mask, bool)
    me.vertices.foreach_set("select", mask)
    ev = np.empty(len(me.edges) * 2, np.int32)
    me.edges.foreach_get("vertices", ev)
    me.edges.foreach_set("select", mask[ev.reshape(-1, 2)].all(axis=1))
    lv = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", lv)
    starts = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_start", starts)
    me.polygons.foreach_set("select", np.logical_and.reduceat(mask[lv], starts))
    me.update()


def undo_to_before(name):
    """Background mode has no window, so operators do not push undo steps
    themselves: the tests push around them as the UI would. Call
    undo_point(name) before an operator and undo_to_before(name) after it."""
    bpy.ops.ed.undo_push(message="after " + name)
    bpy.ops.ed.undo()
    return bpy.data.objects["Sphere"]


def undo_point(name):
    bpy.ops.ed.undo_push(message="before " + name)


def write_obj(obj, path):
    """The object's mesh as an OBJ file (positions and polygons)."""
    me = obj.data
    with open(path, "w") as f:
        f.writelines("v %r %r %r\n" % tuple(v.co) for v in me.vertices)
        f.writelines("f " + " ".join(str(i + 1) for i in p.vertices) + "\n" for p in me.polygons)
    return path


def run_op(op, **kw):
    result = op(**kw)
    check(result == {"FINISHED"}, "%s(%s) returned %s" % (op.idname_py(), kw, result))
    return result


# ------------------------------------------------------------------ install


def check_properties(op, stage, names=None):
    """The operator's Blender properties of `stage`'s options (all, or `names`)
    equal the option table as the library lists it (fm_stage_option): type,
    description, default, hard range (Blender ints are 32-bit; an exclusive
    minimum is nudged up) and choices."""
    module, name = op.bl_idname.split(".")
    props = getattr(getattr(bpy.ops, module), name).get_rna_type().properties
    for o in stage["options"]:
        if names is not None and o["name"] not in names:
            continue
        what = "%s.%s" % (stage["name"], o["name"])
        p = props.get(o["name"])
        check(p is not None, what + ": a property")
        if p is None:
            continue
        check(p.description == o["help"], what + ": description is the option's help")
        kind, default, lo, hi = o["type"], o["default"], o["min"], o["max"]
        if kind == "boolean":
            check(p.type == "BOOLEAN", what + ": a BoolProperty")
            check(p.default == (default in ("true", "1", "yes", "on")), what + ": default")
        elif kind == "integer":
            check(p.type == "INT", what + ": an IntProperty")
            check(p.default == int(default), what + ": default %s" % default)
            check(p.hard_min == max(int(lo) if lo != float("-inf") else -2**31, -2**31),
                  what + ": min")
            check(p.hard_max == min(int(hi) if hi != float("inf") else 2**31 - 1, 2**31 - 1),
                  what + ": max")
        elif kind == "number":
            check(p.type == "FLOAT", what + ": a FloatProperty")
            # Blender stores single precision
            near(p.default, float(default), 1e-6 * max(1.0, abs(float(default))),
                 what + ": default")
            if lo != float("-inf"):
                want = lo + max(1e-6, abs(lo) * 1e-6) if o["min_exclusive"] else lo
                near(p.hard_min, want, 1e-6 * max(1.0, abs(want)), what + ": min")
            if hi != float("inf"):
                near(p.hard_max, hi, 1e-6 * max(1.0, abs(hi)), what + ": max")
        elif kind == "choice":
            check(p.type == "ENUM", what + ": an EnumProperty")
            check([i.identifier for i in p.enum_items] == list(o["choices"]),
                  what + ": choices %s" % (o["choices"],))
            check(p.default == default, what + ": default %s" % default)
        else:
            check(p.type == "STRING" and p.default == default, what + ": a StringProperty")


def install():
    t0 = time.perf_counter()
    bpy.ops.preferences.addon_install(filepath=ZIP, overwrite=True)
    bpy.ops.preferences.addon_enable(module="fairmesh_blender")
    import fairmesh_blender
    from fairmesh_blender import fmlib
    installed = os.path.dirname(os.path.abspath(fairmesh_blender.__file__))
    scripts = bpy.utils.user_resource("SCRIPTS")
    print("installed into", installed, "in %.2f s" % (time.perf_counter() - t0))
    check(installed.startswith(os.path.abspath(scripts)), "the add-on is the installed copy")
    check(hasattr(bpy.ops.fairmesh, "fair"), "operators registered")
    fmlib.load()
    # one operator per stage of the bundled library, with the stage's options
    stages = fmlib.stages()
    typed = fmlib.has_typed()
    for s in stages:
        if typed and s["name"] == "fit":
            # the typed Fit operator replaces the generated one: a target
            # object (or file) plus the stage's other options
            op = getattr(bpy.types, "FAIRMESH_OT_fit", None)
            check(op is not None and not hasattr(bpy.types, "FAIRMESH_OT_stage_fit"),
                  "fit: the typed operator replaces the generated one")
            if op is not None:
                check(set(op.fit_names) | {"target"} == {o["name"] for o in s["options"]},
                      "fit: the operator has the stage's options")
                check_properties(op, s, set(op.fit_names))
                check("UNDO" in op.bl_options, "fit supports undo")
            continue
        op = getattr(bpy.types, "FAIRMESH_OT_stage_" + s["name"], None)
        check(op is not None and hasattr(bpy.ops.fairmesh, "stage_" + s["name"]),
              "operator for stage %s" % s["name"])
        if op is not None:
            check(set(op.stage_option_names) == {o["name"] for o in s["options"]},
                  "%s: the operator has the stage's options" % s["name"])
            check_properties(op, s)
            check("UNDO" in op.bl_options, "%s supports undo" % s["name"])
    names = {s["name"] for s in stages}
    extra = (("simplify" in names and "improve" in names) + ("fit" in names) - ("fit" in names)
             if typed else 0)
    extra += 1 if fmlib.has_pipelines() else 0
    check(len(fairmesh_blender._STAGE_OPERATORS) == len(stages) + extra,
          "one operator per stage (fit typed), plus Simplify + Improve and Run Pipeline")
    if typed and "simplify" in names and "improve" in names:
        check(hasattr(bpy.types, "FAIRMESH_OT_simplify_improve"), "Simplify + Improve operator")
        op = getattr(bpy.types, "FAIRMESH_OT_simplify_improve", None)
        if op is not None:
            by_name = {s["name"]: s for s in stages}
            check_properties(op, by_name["simplify"], set(op.simplify_names))
            check_properties(op, by_name["improve"], set(op.improve_names) - {"lock_border"})
    print("library", fmlib.library_path(), "fairmesh", fmlib.version(), "stages",
          fmlib.capabilities())
    check(fmlib.library_path().startswith(installed), "the bundled library is used")
    return fmlib


# ------------------------------------------------------------------ tests


def test_fair(fmlib):
    reset_scene()
    obj = noisy_sphere()
    V0 = positions(obj)
    uv0 = uvs(obj)
    w0 = group_weights(obj)
    e0 = sphere_error(V0)
    undo_point("fair")
    run_op(bpy.ops.fairmesh.fair, fidelity=0.3)
    V1 = positions(obj)
    e1 = sphere_error(V1)
    print("  fair: mean distance to the sphere %.5f -> %.5f" % (e0, e1))
    check(len(V1) == len(V0) == 2562, "vertex count kept (2562)")
    check(e1 < 0.6 * e0, "fairing brings the noisy sphere closer to the sphere")
    check(np.array_equal(uvs(obj), uv0), "UVs unchanged")
    check(np.array_equal(group_weights(obj), w0), "vertex group weights unchanged")
    basis = positions(obj, "Basis")
    check(np.abs(basis - V1).max() < 1e-6, "the basis shape key follows the mesh")
    # fairing is linear: the scaled and shifted keys are faired consistently
    check(np.abs(positions(obj, "Inflate") - 1.2 * V1).max() < 1e-5, "Inflate = 1.2 x faired")
    check(np.abs(positions(obj, "Shift") - (V1 + [0.1, 0, 0])).max() < 1e-5,
          "Shift = faired + (0.1, 0, 0)")

    # undo restores the noisy sphere
    check("UNDO" in bpy.types.FAIRMESH_OT_fair.bl_options, "fair supports undo")
    obj = undo_to_before("fair")
    check(np.array_equal(positions(obj), V0), "undo restores the positions")

    # only selected: the cap z > 0.3 moves, the rest is pinned bit for bit
    obj = bpy.data.objects["Sphere"]
    bpy.context.view_layer.objects.active = obj
    V0 = positions(obj)
    cap = V0[:, 2] > 0.3
    select_vertices(obj, cap)
    run_op(bpy.ops.fairmesh.fair, fidelity=0.0, only_selected=True)
    V1 = positions(obj)
    check(np.array_equal(V1[~cap], V0[~cap]), "unselected vertices do not move")
    check(np.abs(V1[cap] - V0[cap]).max() > 1e-3, "selected vertices move")
    # the same in edit mode
    bpy.ops.object.mode_set(mode="EDIT")
    run_op(bpy.ops.fairmesh.fair, fidelity=0.0, only_selected=True)
    check(obj.mode == "EDIT", "edit mode restored")
    bpy.ops.object.mode_set(mode="OBJECT")
    V2 = positions(obj)
    check(np.array_equal(V2[~cap], V0[~cap]), "edit mode: unselected vertices do not move")
    # a harmonic fill is idempotent (same solve on its own output)
    check(np.abs(V2 - V1).max() < 1e-5, "refairing a faired region changes nothing")


_HOST_STAGE = []  # keeps the ctypes callback alive


def register_python_stage(fmlib):
    """A host stage written in Python through fm_register_stage ("py_scale":
    scales about the origin), so the generated-operator path runs even when
    the library has no built-in stages yet."""
    import ctypes

    lib = fmlib.library()
    STAGE_FN = ctypes.CFUNCTYPE(ctypes.c_int32, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)

    class Definition(ctypes.Structure):
        _fields_ = [("size", ctypes.c_size_t), ("name", ctypes.c_char_p),
                    ("summary", ctypes.c_char_p), ("options", ctypes.c_void_p),
                    ("option_count", ctypes.c_size_t), ("changes_connectivity", ctypes.c_int32),
                    ("run", STAGE_FN), ("user_data", ctypes.c_void_p)]

    def run(handle, args, _user):
        factor = ctypes.c_double()
        if lib.fm_stage_get_number(ctypes.c_void_p(args), b"factor", ctypes.byref(factor)) != 0:
            return 1
        mesh = fmlib.Mesh(None, None, None, _handle=ctypes.c_void_p(handle))
        try:
            mesh.set_positions(mesh.positions() * factor.value)
        finally:
            mesh._h = None  # borrowed handle: not ours to destroy
        return 0

    lib.fm_stage_get_number.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]
    lib.fm_stage_get_number.restype = ctypes.c_int32
    lib.fm_register_stage.argtypes = [ctypes.c_void_p]
    lib.fm_register_stage.restype = ctypes.c_int32
    spec = fmlib.OptionSpec.default()
    spec.name, spec.help, spec.default_value = b"factor", b"scale factor", b"1.01"
    spec.min, spec.min_exclusive = 0.0, 1
    d = Definition()
    lib.fm_stage_definition_init(ctypes.byref(d), ctypes.sizeof(d))
    d.name, d.summary = b"py_scale", b"Scales the mesh (a host stage in Python)"
    d.options, d.option_count = ctypes.addressof(spec), 1
    d.run = STAGE_FN(run)
    _HOST_STAGE.extend([d, spec])
    fmlib.check(lib.fm_register_stage(ctypes.byref(d)))
    # the add-on makes its stage operators when it is enabled
    bpy.ops.preferences.addon_disable(module="fairmesh_blender")
    bpy.ops.preferences.addon_enable(module="fairmesh_blender")
    check(hasattr(bpy.ops.fairmesh, "stage_py_scale"), "operator of the Python host stage")


def test_stages(fmlib):
    """Every stage of the bundled library through its generated operator,
    with its defaults: the mesh stays valid, UVs, vertex groups, materials and
    shape keys survive, undo restores, Only Selected keeps the rest in place
    (for stages that keep connectivity)."""
    fmlib.library().fm_stage_definition_init.argtypes = [fmlib.ctypes.c_void_p, fmlib.ctypes.c_size_t]
    register_python_stage(fmlib)
    stages = fmlib.stages()
    print("  stages:", [s["name"] for s in stages])
    for s in stages:
        name = s["name"]
        reset_scene()
        obj = noisy_sphere()
        add_materials(obj)
        V0 = positions(obj)
        nf0 = len(obj.data.polygons)
        typed_fit = name == "fit" and fmlib.has_typed()
        op = bpy.ops.fairmesh.fit if typed_fit else getattr(bpy.ops.fairmesh, "stage_" + name)
        undo_point(name)
        # stages that need an input besides the mesh get one: fit fits the cage
        # to a target surface file (here the sphere itself, written as OBJ)
        extra = {}
        if any(o["name"] == "target" for o in s["options"]):
            # the typed operator's file alternative is target_file
            extra["target_file" if typed_fit else "target"] = write_obj(
                obj, os.path.join(tempfile.mkdtemp(), "target.obj"))
        t0 = time.perf_counter()
        run_op(op, **extra)
        me = obj.data
        V1 = positions(obj)
        print("  %s: %d -> %d vertices, %d -> %d faces, mean distance to the sphere %.5f -> "
              "%.5f (%.2f s)" % (name, len(V0), len(V1), nf0, len(me.polygons), sphere_error(V0),
                                 sphere_error(V1), time.perf_counter() - t0))
        check(np.isfinite(V1).all() and len(me.polygons) > 0, "%s: a valid mesh" % name)
        check(sphere_error(V1) < 0.05, "%s: still close to the sphere" % name)
        check("UVMap" in me.uv_layers, "%s: UV map kept" % name)
        check(len(me.materials) == 2, "%s: materials kept" % name)
        check(me.shape_keys is not None and [k.name for k in me.shape_keys.key_blocks] ==
              ["Basis", "Inflate", "Shift"], "%s: shape keys kept in order" % name)
        check(np.abs(positions(obj, "Basis") - V1).max() < 1e-6, "%s: basis = mesh" % name)
        check("top" in obj.vertex_groups, "%s: vertex group kept" % name)
        if name == "py_scale":
            check(np.abs(V1 - 1.01 * V0).max() < 1e-6, "py_scale: 1.01 x the input")
            check(np.abs(positions(obj, "Inflate") - 1.2 * V0).max() < 1e-6,
                  "py_scale: shape keys are absolute, the host stage left them")
        if not s["changes_connectivity"]:
            check(len(V1) == len(V0), "%s: vertex count kept" % name)
        if not s["changes_connectivity"] and name != "py_scale":
            check(np.abs(positions(obj, "Shift") - (V1 + [0.1, 0, 0])).max() < 0.02,
                  "%s: Shift key follows" % name)
        obj = undo_to_before(name)
        check(np.array_equal(positions(obj), V0), "%s: undo restores the mesh" % name)
        if not s["changes_connectivity"]:
            cap = V0[:, 2] > 0.3
            select_vertices(obj, cap)
            run_op(op, only_selected=True, **extra)
            V2 = positions(obj)
            check(np.array_equal(V2[~cap], V0[~cap]), "%s: unselected vertices do not move" % name)


def shape_names(obj):
    me = obj.data
    return [k.name for k in me.shape_keys.key_blocks] if me.shape_keys is not None else []


def test_simplify_improve(fmlib):
    """Simplify + Improve (fm_simplify_improve): the face count of the ratio,
    better triangles than Simplify alone, close to the sphere, UVs with their
    seam, materials, vertex group and shape keys kept, one undo step."""
    if not hasattr(bpy.types, "FAIRMESH_OT_simplify_improve"):
        print("  SKIP: the library has no typed calls or no simplify/improve stages")
        return
    # Simplify alone, for comparison
    reset_scene()
    obj = noisy_sphere()
    add_materials(obj)
    run_op(bpy.ops.fairmesh.stage_simplify, ratio=0.25, max_distance=0.0)
    angle_simplified = min_angle_mean(obj)
    nf_simplified = len(obj.data.polygons)

    reset_scene()
    obj = noisy_sphere()
    add_materials(obj)
    V0 = positions(obj)
    nf0 = len(obj.data.polygons)
    span0 = uv_span(obj)
    undo_point("simplify_improve")
    t0 = time.perf_counter()
    # at the face target: the noise is beyond the default distance cap
    run_op(bpy.ops.fairmesh.simplify_improve, ratio=0.25, max_distance=0.0)
    from fairmesh_blender import operators
    report = operators.LAST_RESULT["report"]
    check(report["stage"] == "simplify+improve" and report["metrics"]["output_faces"] == 1280 and
          report["notes"].get("reference") == "reference mesh",
          "one call: simplify, then improve against the dense mesh")
    me = obj.data
    V1 = positions(obj)
    angle = min_angle_mean(obj)
    print("  simplify+improve: %d -> %d faces (simplify alone %d), mean smallest angle %.2f "
          "(simplify alone %.2f), distance to the sphere %.5f -> %.5f, uv span %.3f (%.2f s)" % (
              nf0, len(me.polygons), nf_simplified, angle, angle_simplified, sphere_error(V0),
              sphere_error(V1), uv_span(obj), time.perf_counter() - t0))
    check(nf0 == 5120 and len(me.polygons) == nf_simplified, "the face count of Simplify")
    check(abs(len(me.polygons) - 1280) <= 16, "ratio 0.25 of 5120 faces: %d" % len(me.polygons))
    check(angle > angle_simplified + 2.0, "better triangles than Simplify alone")
    check(sphere_error(V1) < 0.015, "still on the noisy sphere")
    check(me.validate(verbose=False) is False, "a valid mesh")
    # UVs: the map is there, one value per loop, in range, and faces across the
    # seam kept their shifted u (a span < 0.5 means no face wraps around)
    check("UVMap" in me.uv_layers, "UV map kept")
    uv = uvs(obj)
    check(len(uv) == len(me.loops) and np.isfinite(uv).all(), "one UV per loop")
    # (faces near the poles span much of u: compare with the input's largest span)
    check(uv[:, 0].min() >= -1e-6 and uv[:, 0].max() <= 1.5 and uv_span(obj) <= span0 + 1e-6,
          "UVs in range, the seam kept (largest face span %.3f, input %.3f)" % (uv_span(obj),
                                                                                span0))
    check(np.abs(uv - uv.mean(axis=0)).max() > 0.2, "UVs are not collapsed")
    check(len(me.materials) == 2 and set(np.unique([p.material_index for p in me.polygons])) ==
          {0, 1}, "both materials used")
    check(shape_names(obj) == ["Basis", "Inflate", "Shift"], "shape keys kept in order")
    basis = positions(obj, "Basis")
    check(np.abs(basis - V1).max() < 1e-6, "basis = mesh")
    # the keys keep their offsets: Shift is the mesh + 0.1 x, Inflate ~1.2 x
    check(np.abs(positions(obj, "Shift") - (V1 + [0.1, 0, 0])).max() < 0.03,
          "Shift follows the mesh (%.4f)" % np.abs(positions(obj, "Shift") -
                                                  (V1 + [0.1, 0, 0])).max())
    r = np.linalg.norm(positions(obj, "Inflate"), axis=1) / np.linalg.norm(V1, axis=1)
    check(np.abs(r - 1.2).max() < 0.05, "Inflate ~1.2 x the mesh (%.4f)" % np.abs(r - 1.2).max())
    w = group_weights(obj)
    check("top" in obj.vertex_groups and w.max() > 0.5 and w.min() >= 0, "vertex group kept")
    # one undo step restores the dense mesh
    obj = undo_to_before("simplify_improve")
    check(len(obj.data.polygons) == 5120 and np.array_equal(positions(obj), V0),
          "one undo restores the input")

    # the quality setting: the remeshing runs, rounder triangles, same face count
    reset_scene()
    obj = noisy_sphere()
    run_op(bpy.ops.fairmesh.simplify_improve, ratio=0.25, quality=True, max_distance=0.0)
    report = operators.LAST_RESULT["report"]
    angle_quality = min_angle_mean(obj)
    print("  simplify+improve, quality: mean smallest angle %.2f (default %.2f), %d remesh moves"
          % (angle_quality, angle, report["metrics"].get("remesh_moves", -1)))
    check(report["metrics"].get("remesh_moves", 0) > 0, "quality runs the remeshing")
    check(abs(len(obj.data.polygons) - 1280) <= 16, "quality: the ratio's face count")
    check(angle_quality > angle + 1.0, "quality: rounder triangles than the default")
    check(sphere_error(positions(obj)) < 0.015, "quality: still on the noisy sphere")

    # Polish off: the global solve alone (no polished vertex), rounder with it
    result = {}
    for polish in (True, False):
        reset_scene()
        obj = noisy_sphere()
        run_op(bpy.ops.fairmesh.simplify_improve, ratio=0.25, polish=polish)
        result[polish] = (min_angle_mean(obj),
                          operators.LAST_RESULT["report"]["metrics"].get("polished_vertices", -1))
    print("  simplify+improve: mean smallest angle %.2f polished (%d vertices), %.2f polish off" % (
        result[True][0], result[True][1], result[False][0]))
    check(result[False][1] == 0 and result[True][1] > 0, "polish off moves nothing")
    check(result[True][0] > result[False][0], "the polish rounds the triangles")


def sphere_object(name, subdivisions, radius, location, scale):
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=subdivisions, radius=radius,
                                          location=location, scale=scale)
    obj = bpy.context.active_object
    obj.name = name
    return obj


def world_positions(obj):
    V = positions(obj)
    M = np.array(obj.matrix_world)
    return V @ M[:3, :3].T + M[:3, 3]


def test_fit_object(fmlib):
    """Fit Cage to Target with a target mesh object: its evaluated mesh (a
    Displace modifier applied) in the cage's space; UVs and shape keys kept;
    the fitted surface on the target; undo; errors."""
    if not hasattr(bpy.types, "FAIRMESH_OT_fit"):
        print("  SKIP: the library has no typed calls or no fit stage")
        return
    reset_scene()
    # target: unit sphere at (3, 0, 0), displaced along its normals by 0.25 by
    # a modifier: the evaluated surface is a sphere of radius 1.25
    target = sphere_object("Target", 4, 1.0, (3.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    mod = target.modifiers.new("Displace", "DISPLACE")
    mod.strength = 0.5  # (1 - mid level 0.5) * 0.5 = 0.25 along the normal
    # cage: a coarse noisy sphere (UVs, group, shape keys) around the target,
    # off its centre, rotated and scaled (the fit runs in the cage's space)
    cage = noisy_sphere("Cage", subdivisions=2, noise=0.05)
    cage.location = (3.1, 0.1, -0.05)
    cage.rotation_euler = (0.3, 0.0, 0.5)
    cage.scale = (1.3, 1.2, 1.25)
    bpy.context.view_layer.update()
    V0 = positions(cage)
    uv0 = uvs(cage)
    inflate0 = positions(cage, "Inflate") - V0
    undo_point("fit")
    t0 = time.perf_counter()
    run_op(bpy.ops.fairmesh.fit, target="Target", levels=2)
    V1 = positions(cage)
    W = world_positions(cage)
    c = W.mean(axis=0)
    radii = np.linalg.norm(W - [3.0, 0.0, 0.0], axis=1)
    print("  fit to object: %d cage vertices, world centre (%.3f, %.3f, %.3f), cage radii "
          "%.3f..%.3f (%.2f s)" % (len(V1), c[0], c[1], c[2], radii.min(), radii.max(),
                                  time.perf_counter() - t0))
    from fairmesh_blender import operators
    m = operators.LAST_RESULT["report"]["metrics"]
    print("  fit report: rms distance %.5f -> %.5f, max %.5f -> %.5f, %d iterations" % (
        m["rms_before"], m["rms_after"], m["max_before"], m["max_after"], m["iterations"]))
    check(len(V1) == len(V0) == 42, "vertex count kept (42)")
    # in the cage's space (scaled ~1.25): the limit surface moved onto the
    # displaced target, and the cage vertices lie outside it
    check(m["rms_before"] > 0.05 and m["rms_after"] < 0.01, "the fit closes the distance")
    check(m["target_triangles"] == len(bpy.data.objects["Target"].data.polygons) == 1280,
          "the target's faces were passed (%d)" % m["target_triangles"])
    check(radii.min() > 1.25, "the cage lies outside its limit surface (radius 1.25)")
    check(np.array_equal(uvs(cage), uv0), "UVs unchanged")
    check(shape_names(cage) == ["Basis", "Inflate", "Shift"], "shape keys kept")
    check(np.abs((positions(cage, "Inflate") - V1) - inflate0).max() < 1e-5,
          "shape keys keep their offsets")
    # one undo step back to the noisy cage
    bpy.ops.ed.undo_push(message="after fit")
    bpy.ops.ed.undo()
    cage = bpy.data.objects["Cage"]
    target = bpy.data.objects["Target"]
    check(np.array_equal(positions(cage), V0), "undo restores the cage")
    # its subdivision surface lies on the evaluated target (radius 1.25, not 1)
    bpy.context.view_layer.objects.active = cage
    run_op(bpy.ops.fairmesh.fit, target="Target", levels=2, output="surface")
    R = np.linalg.norm(world_positions(cage) - [3.0, 0.0, 0.0], axis=1)
    print("  fit surface: %d vertices, radius %.4f..%.4f" % (len(R), R.min(), R.max()))
    check(len(cage.data.polygons) == 80 * 16, "output surface: 1280 faces")
    check(np.abs(R - 1.25).max() < 0.02, "the fitted surface is on the displaced target")
    check("UVMap" in cage.data.uv_layers and shape_names(cage) == ["Basis", "Inflate", "Shift"],
          "UVs and shape keys survive the surface output")
    bpy.ops.ed.undo_push(message="after fit surface")
    bpy.ops.ed.undo()
    cage = bpy.data.objects["Cage"]
    target = bpy.data.objects["Target"]
    # with the target selected and the cage active, the target is found
    bpy.context.view_layer.objects.active = cage
    for o in bpy.data.objects:
        o.select_set(True)
    run_op(bpy.ops.fairmesh.fit, levels=1)
    check(operators.LAST_RESULT.get("target") == "Target" and
          operators.LAST_RESULT["report"]["metrics"]["rms_after"] < 0.02,
          "the selected target is used")
    # errors: the cage itself, a missing object, nothing at all
    for kw, text in ((dict(target="Cage"), "the cage itself"),
                     (dict(target="Nope"), "no object named 'Nope'")):
        try:
            result = bpy.ops.fairmesh.fit(**kw)
            check(result == {"CANCELLED"}, "%s cancels" % kw)
        except RuntimeError as e:
            check(text in str(e), "error %r names the problem: %s" % (kw, e))
    target.select_set(False)
    try:
        result = bpy.ops.fairmesh.fit()
        check(result == {"CANCELLED"}, "no target cancels")
    except RuntimeError as e:
        check("needs a target" in str(e), "no target: %s" % e)


def test_run_pipeline(fmlib):
    """Run Pipeline (fm_run_pipeline): a pipeline file's simplify + improve is
    what Simplify + Improve does; a denoise file keeps connectivity and undoes
    in one step; a missing or malformed file cancels, naming it, with the mesh
    unchanged."""
    if not hasattr(bpy.types, "FAIRMESH_OT_run_pipeline"):
        print("  SKIP: the library has no fm_run_pipeline")
        return
    from fairmesh_blender import operators
    folder = tempfile.mkdtemp(prefix="fairmesh_pipeline_")
    files = {
        "si.json": '{"stages": [{"stage": "simplify", "ratio": 0.25}, {"stage": "improve"}]}',
        "denoise.json": '{"stages": [{"stage": "denoise", "strength": 0.5}]}',
        "bad.json": '{"stages": [{"stage": "simplify", "ratio": 2}]}',
        "broken.json": '{"stages": [',
    }
    for name, text in files.items():
        with open(os.path.join(folder, name), "w") as f:
            f.write(text)

    reset_scene()
    obj = noisy_sphere()
    run_op(bpy.ops.fairmesh.simplify_improve, ratio=0.25)
    V_combined = positions(obj)
    reset_scene()
    obj = noisy_sphere()
    run_op(bpy.ops.fairmesh.run_pipeline, filepath=os.path.join(folder, "si.json"))
    report = operators.LAST_RESULT["report"]
    V = positions(obj)
    print("  run pipeline si.json: %d faces, report %s" % (len(obj.data.polygons),
                                                          report.get("stage")))
    check(report["stage"] == "simplify+improve" and
          report["notes"].get("reference") == "reference mesh",
          "both stages, improve against the mesh before simplification")
    check(V.shape == V_combined.shape and np.abs(V - V_combined).max() < 1e-6,
          "the same mesh as Simplify + Improve")
    check(obj.data.validate(verbose=False) is False, "a valid mesh")

    reset_scene()
    obj = noisy_sphere()
    V0 = positions(obj)
    undo_point("run_pipeline")
    run_op(bpy.ops.fairmesh.run_pipeline, filepath=os.path.join(folder, "denoise.json"))
    V1 = positions(obj)
    check(V1.shape == V0.shape and np.abs(V1 - V0).max() > 1e-3, "denoise moved the vertices")
    check(sphere_error(V1) < sphere_error(V0), "closer to the sphere (%.5f -> %.5f)" % (
        sphere_error(V0), sphere_error(V1)))
    obj = undo_to_before("run_pipeline")
    check(np.array_equal(positions(obj), V0), "one undo restores the input")

    for name, text in (("missing.json", "cannot read the pipeline file"),
                       ("bad.json", "ratio"), ("broken.json", "invalid JSON")):
        path = os.path.join(folder, name)
        try:
            result = bpy.ops.fairmesh.run_pipeline(filepath=path)
            check(result == {"CANCELLED"}, "%s cancels" % name)
        except RuntimeError as e:
            check(text in str(e) and path in str(e), "%s: the error names the file and %r: %s" %
                  (name, text, e))
        check(np.array_equal(positions(obj), V0), "%s: the mesh is unchanged" % name)


TESTS = [("fair", test_fair), ("stages", test_stages), ("simplify_improve", test_simplify_improve),
         ("fit_object", test_fit_object), ("run_pipeline", test_run_pipeline)]


def main():
    print("fairmesh add-on test, zip", ZIP)
    try:
        fmlib = install()
    except Exception:
        traceback.print_exc()
        return 1
    for name, fn in TESTS:
        print("[%s]" % name)
        t0 = time.perf_counter()
        try:
            fn(fmlib)
        except Exception:
            traceback.print_exc()
            FAILURES.append("%s raised" % name)
        print("  %.2f s" % (time.perf_counter() - t0))
    print("%d checks, %d failures" % (CHECKS[0], len(FAILURES)))
    return 1 if FAILURES else 0


sys.exit(main())
