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
    p = co[lv]
    uv = np.stack([np.arctan2(p[:, 1], p[:, 0]) / (2 * math.pi) + 0.5,
                   np.arccos(np.clip(p[:, 2] / np.linalg.norm(p, axis=1), -1, 1)) / math.pi], 1)
    layer.data.foreach_set("uv", uv.astype(np.float32).reshape(-1))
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
    bpy.ops.ed.undo_push(message="before fair")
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

    # undo restores the noisy sphere. Background mode has no window, so
    # operators do not push their own undo steps: push around the operator as
    # the UI would (the operator declares UNDO, checked below).
    check("UNDO" in bpy.types.FAIRMESH_OT_fair.bl_options, "fair supports undo")
    bpy.ops.ed.undo_push(message="after fair")
    bpy.ops.ed.undo()
    obj = bpy.data.objects["Sphere"]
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


TESTS = [("fair", test_fair)]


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
