# Headless Blender test of the fairmesh add-on:
#   blender -b --factory-startup --python tests/blender/test_addon.py -- fairmesh_blender.zip
# Installs the zip like a user would, builds a noisy ico sphere with a UV map,
# a vertex group and shape keys, runs every operator the bundled library
# supports and checks vertex counts, distances, undo, and that UVs, vertex
# groups and shape keys survive. Exit status: 0 pass, 1 failure, 77 skipped.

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


def run_op(op, **kw):
    result = op(**kw)
    check(result == {"FINISHED"}, "%s(%s) returned %s" % (op.idname_py(), kw, result))
    return result


# ------------------------------------------------------------------ install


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
    # every operator the add-on ships must find its stage in the bundled library
    for op in fairmesh_blender.operators.OPERATORS:
        check(op.stage in fmlib.capabilities(), "%s: stage %s in the library" % (op.bl_idname, op.stage))
    fmlib.load()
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


def test_denoise(fmlib):
    reset_scene()
    obj = noisy_sphere()
    V0, uv0, w0 = positions(obj), uvs(obj), group_weights(obj)
    e0 = sphere_error(V0)
    check("UNDO" in bpy.types.FAIRMESH_OT_denoise.bl_options, "denoise supports undo")
    undo_point("denoise")
    run_op(bpy.ops.fairmesh.denoise, strength=0.5)
    V1 = positions(obj)
    e1 = sphere_error(V1)
    print("  denoise: mean distance to the sphere %.5f -> %.5f" % (e0, e1))
    check(len(V1) == 2562, "vertex count kept")
    check(e1 < 0.5 * e0, "denoising brings the noisy sphere closer to the sphere")
    vol0 = (4.0 / 3.0) * math.pi * np.mean(np.linalg.norm(V0, axis=1)) ** 3
    vol1 = (4.0 / 3.0) * math.pi * np.mean(np.linalg.norm(V1, axis=1)) ** 3
    near(vol1 / vol0, 1.0, 0.01, "no shrinkage (mean radius cubed)")
    check(np.array_equal(uvs(obj), uv0), "UVs unchanged")
    check(np.array_equal(group_weights(obj), w0), "vertex group weights unchanged")
    check(np.abs(positions(obj, "Basis") - V1).max() < 1e-6, "basis follows the mesh")
    # shape keys are denoised with the same (linear) solve
    check(np.abs(positions(obj, "Inflate") - 1.2 * V1).max() < 1e-5, "Inflate = 1.2 x denoised")
    check(np.abs(positions(obj, "Shift") - (V1 + [0.1, 0, 0])).max() < 1e-5,
          "Shift = denoised + (0.1, 0, 0)")
    # stronger smoothing gets closer still (redo with another strength)
    obj = undo_to_before("denoise")
    check(np.array_equal(positions(obj), V0), "undo restores the noisy sphere")
    undo_point("strong")
    run_op(bpy.ops.fairmesh.denoise, strength=1.0)
    e2 = sphere_error(positions(obj))
    print("  denoise strength 1: %.5f" % e2)
    check(e2 < e1, "strength 1 smooths more than 0.5")
    # only selected
    obj = undo_to_before("strong")
    check(np.array_equal(positions(obj), V0), "undo restores the noisy sphere again")
    cap = V0[:, 2] > 0.3
    select_vertices(obj, cap)
    run_op(bpy.ops.fairmesh.denoise, strength=0.5, only_selected=True)
    V3 = positions(obj)
    check(np.array_equal(V3[~cap], V0[~cap]), "unselected vertices do not move")
    check(sphere_error(V3[cap]) < 0.7 * sphere_error(V0[cap]), "the selection is denoised")


def test_simplify_improve(fmlib):
    reset_scene()
    obj = noisy_sphere(noise=0.0)
    add_materials(obj)
    span0 = uv_span(obj)
    nf0 = len(obj.data.polygons)
    check("UNDO" in bpy.types.FAIRMESH_OT_simplify.bl_options, "simplify supports undo")
    # without improve first, as the baseline of triangle quality
    undo_point("plain simplify")
    run_op(bpy.ops.fairmesh.simplify, ratio=0.25, improve=False)
    q_plain = min_angle_mean(obj)
    obj = undo_to_before("plain simplify")
    check(len(obj.data.polygons) == nf0 and len(obj.data.materials) == 2,
          "undo restores the dense mesh")
    run_op(bpy.ops.fairmesh.simplify, ratio=0.25, improve=True)
    me = obj.data
    V = positions(obj)
    nf = len(me.polygons)
    q = min_angle_mean(obj)
    print("  simplify + improve: %d -> %d faces, %d vertices; min angle mean %.2f (plain %.2f), "
          "distance to the sphere %.5f" % (nf0, nf, len(V), q, q_plain, sphere_error(V)))
    check(abs(nf - nf0 / 4) <= 8, "a quarter of the faces")
    check(q > q_plain + 1.0, "improve makes better triangles than plain simplification")
    check(sphere_error(V) < 0.01, "still on the sphere")
    check("UVMap" in me.uv_layers and uv_span(obj) <= span0 + 1e-6, "UVs kept, seam not crossed")
    check(len(me.materials) == 2, "materials kept")
    mat = np.empty(nf, np.int32)
    me.polygons.foreach_get("material_index", mat)
    cx = np.array([p.center.x for p in me.polygons])
    check(np.all(mat[cx > 0.1] == 1) and np.all(mat[cx < -0.1] == 0), "material indices follow")
    # vertex groups: each survivor keeps its weight (= its original z, moved a little)
    w = group_weights(obj)
    check(np.abs(w - np.maximum(V[:, 2], 0))[np.abs(V[:, 2]) > 0.1].max() < 0.1,
          "vertex group weights carried")
    check(me.shape_keys is not None and [k.name for k in me.shape_keys.key_blocks] ==
          ["Basis", "Inflate", "Shift"], "shape keys recreated in order")
    check(np.abs(positions(obj, "Basis") - V).max() < 1e-6, "basis = mesh")
    check(np.abs(positions(obj, "Inflate") - 1.2 * V).max() < 0.02, "Inflate follows (1.2 x)")
    check(np.abs(positions(obj, "Shift") - (V + [0.1, 0, 0])).max() < 0.02, "Shift follows")
    check(me.shape_keys.key_blocks["Inflate"].relative_key.name == "Basis", "relative key kept")


def test_improve(fmlib):
    reset_scene()
    obj = noisy_sphere(noise=0.0)
    run_op(bpy.ops.fairmesh.simplify, ratio=0.25, improve=False)
    V0 = positions(obj)
    q0 = min_angle_mean(obj)
    uv0 = uvs(obj)
    check("UNDO" in bpy.types.FAIRMESH_OT_improve.bl_options, "improve supports undo")
    undo_point("improve")
    run_op(bpy.ops.fairmesh.improve)
    V1 = positions(obj)
    q1 = min_angle_mean(obj)
    uv1 = uvs(obj)
    print("  improve: min angle mean %.2f -> %.2f, moved max %.4f" % (q0, q1, np.abs(V1 - V0).max()))
    check(len(V1) == len(V0), "vertex count kept")
    check(q1 > q0 + 1.0, "triangles improved")
    check(sphere_error(V1) < 0.01, "still on the sphere")
    # UVs follow the surface: compare with the spherical coordinates of the
    # new positions, away from the seam and the poles
    me = obj.data
    lv = np.empty(len(me.loops), np.int32)
    me.loops.foreach_get("vertex_index", lv)
    p = V1[lv]
    moved = np.abs(V1 - V0).max(axis=1)[lv] > 1e-4
    ok = moved & (np.abs(p[:, 2]) < 0.9) & (np.abs(p[:, 1]) > 0.2)
    u = np.arctan2(p[:, 1], p[:, 0]) / (2 * math.pi) + 0.5
    err_new = np.abs(uv1[ok, 0] - u[ok]).max()
    err_old = np.abs(uv0[ok, 0] - u[ok]).max()
    print("  improve: UV error %.2e (left unchanged it would be %.2e) over %d corners"
          % (err_new, err_old, int(ok.sum())))
    check(ok.sum() > 100 and err_new < 0.25 * err_old, "UVs re-evaluated on the surface")
    check(np.abs(positions(obj, "Inflate") - 1.2 * V1).max() < 0.02, "shape keys follow")
    # only selected
    obj = undo_to_before("improve")
    check(np.array_equal(positions(obj), V0), "undo restores the simplified mesh")
    cap = V0[:, 2] > 0.3
    select_vertices(obj, cap)
    run_op(bpy.ops.fairmesh.improve, only_selected=True)
    V2 = positions(obj)
    check(np.array_equal(V2[~cap], V0[~cap]), "unselected vertices do not move")
    check(np.abs(V2[cap] - V0[cap]).max() > 1e-3, "selected vertices move")


TESTS = [("fair", test_fair), ("denoise", test_denoise), ("simplify_improve", test_simplify_improve),
         ("improve", test_improve)]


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
