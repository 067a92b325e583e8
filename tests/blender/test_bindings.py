# The add-on's ctypes bindings (plugins/blender/fairmesh_blender/fmlib.py)
# against libfairmesh_c, with the system Python (no Blender needed):
#   python3 test_bindings.py LIBRARY PLUGIN_DIR
# Checks that every struct mirrors fairmesh.h (defaults read back field by
# field), errors arrive as exceptions with the C message, and a solve session
# works. Exit status 0 pass, 1 failure, 77 skipped (no numpy).
import os
import tempfile
import sys

try:
    import numpy as np
except ImportError:
    print("SKIP: numpy missing (apt-get install python3-numpy)")
    sys.exit(77)

from bindings_common import check, failures, load_fmlib  # noqa: E402

LIB, PLUGIN = sys.argv[1], sys.argv[2]
fmlib = load_fmlib(PLUGIN)

fmlib.load(LIB)
check(fmlib.library().fm_abi_version() == 1, "ABI version 1")
check("optimizer" in fmlib.capabilities(), "optimizer capability")

# struct layouts: defaults land in the right fields
s = fmlib.SolverOptions.default()
check(s.size == fmlib.ctypes.sizeof(fmlib.SolverOptions), "solver options size")
check((s.backend, s.ordering, s.threads, s.auto_direct_limit) == (0, 0, 0, 200000),
      "solver options integers %r" % ((s.backend, s.ordering, s.threads, s.auto_direct_limit),))
check(s.cg_tolerance == 1e-10 and s.cg_max_iterations == 20000 and s.compute_energies == 1,
      "solver options tail")
lo = fmlib.LaplacianOptions.default()
check((lo.weights, lo.boundary, lo.cotangent_clamp, lo.clamp_negative) == (0, 0, 1e3, 1),
      "laplacian options %r" % (lo.as_dict(),))
for cls in (fmlib.MeshInfo, fmlib.PrecomputeReport, fmlib.Targets, fmlib.SolveReport):
    check(cls.default().size == fmlib.ctypes.sizeof(cls), "%s size" % cls.__name__)

# a quad mesh round trip and a fairing session
V = np.array([[x, y, 0.0] for y in range(5) for x in range(5)], float)
quads = [[y * 5 + x, y * 5 + x + 1, (y + 1) * 5 + x + 1, (y + 1) * 5 + x]
         for y in range(4) for x in range(4)]
m = fmlib.Mesh(V, [4] * 16, np.array(quads).reshape(-1))
info = m.info()
check((info.vertex_count, info.face_count, info.index_count, info.triangulated) == (25, 16, 64, 0),
      "mesh info %r" % (info.as_dict(),))
sizes, idx = m.faces()
check(list(sizes) == [4] * 16 and list(idx) == list(np.array(quads).reshape(-1)), "faces")
check(np.array_equal(m.positions(), V), "positions")
p = fmlib.Problem(25)
p.set_laplacian(m)
border = [i for i in range(25) if i % 5 in (0, 4) or i // 5 in (0, 4)]
p.add_pins(border)
lifted = V.copy()
lifted[border, 2] = 1.0
X, r = p.solve(V, pin_targets=lifted[border])
# harmonic with the whole border at z = 1: the interior is at z = 1 too
check(np.abs(X[:, 2] - 1.0).max() < 1e-12, "harmonic fill of a constant border")
check(r.residual < 1e-10, "residual")
rep = p.report()
check(rep.factorizations == 1 and rep.unknowns == 9, "precompute report %r" % (rep.as_dict(),))

# errors come back as exceptions with the C message
try:
    fmlib.Mesh(V, [4], [0, 1, 2, 99])
    check(False, "out-of-range index raises")
except fmlib.FairmeshError as e:
    check(e.status == "FM_ERROR_INVALID_ARGUMENT" and "references vertex 99" in str(e), str(e))
# cancel from Python
try:
    q = fmlib.Problem(25)
    q.set_laplacian(m)
    q.add_pins(border)
    q.solve(V, progress=lambda phase, f: True)
    check(False, "cancel raises")
except fmlib.Cancelled as e:
    check("cancelled" in str(e), str(e))

# stages: the registry listing, option checking, errors of unknown stages
for cls in (fmlib.OptionSpec, fmlib.StageInfo):
    check(cls.default().size == fmlib.ctypes.sizeof(cls), "%s size" % cls.__name__)
st = fmlib.stages()
check([s["name"] for s in st] == fmlib.capabilities()[1:], "stages() matches capabilities()")
check(fmlib.library().fm_stage_count() == len(st), "stage count")
check(fmlib.format_options({"a": 0.25, "b": True, "c": 3, "d": "x"}) == "a=0.25,b=true,c=3,d=x",
      "format_options")
try:
    fmlib.format_options({"a": "x,y"})
    check(False, "a ',' in a value is refused")
except ValueError:
    pass
try:
    fmlib.run_stage(m, "no_such_stage")
    check(False, "unknown stage raises")
except fmlib.FairmeshError as e:
    check(e.status == "FM_ERROR_UNSUPPORTED" and "unknown stage 'no_such_stage'" in str(e), str(e))
check(np.array_equal(m.positions(), V), "the mesh is unchanged after the failed run")
check(list(m.face_groups()) == [0] * 16, "no face groups: zeros")
m.set_face_groups(np.arange(16, dtype=np.int32) % 3)
check(list(m.face_groups()) == [i % 3 for i in range(16)], "face groups round trip")
# every stage of this build runs with its defaults on a triangulated grid
tris = np.array([[q[0], q[1], q[2], q[0], q[2], q[3]] for q in quads]).reshape(-1)
for s in st:
    t = fmlib.Mesh(V + np.random.RandomState(1).uniform(-0.05, 0.05, V.shape) * [0, 0, 1], None,
                   tris)
    # stages that need an input besides the mesh get one: fit fits the cage to
    # a target surface file (here the grid itself, written as OBJ)
    extra = {}
    if any(o["name"] == "target" for o in s["options"]):
        target = os.path.join(tempfile.mkdtemp(), "target.obj")
        with open(target, "w") as f:
            f.writelines("v %r %r %r\n" % tuple(p) for p in V)
            f.writelines("f %d %d %d\n" % tuple(1 + tris[3 * i:3 * i + 3])
                         for i in range(len(tris) // 3))
        extra["target"] = target
    try:
        r = fmlib.run_stage(t, s["name"], **extra)
        check(r.get("stage") == s["name"], "%s: report names the stage" % s["name"])
        check(np.isfinite(t.positions()).all(), "%s: finite positions" % s["name"])
    except fmlib.FairmeshError as e:
        check(False, "%s with defaults: %s" % (s["name"], e))
print("stages in this build:", [s["name"] for s in st] or "none")

# typed stage calls: each struct mirrors the header (its size, and the
# defaults read back member by member equal the registered defaults), and a
# typed call equals fm_run_stage with the same values
TYPED = [("denoise", fmlib.DenoiseOptions), ("simplify", fmlib.SimplifyOptions),
         ("improve", fmlib.ImproveOptions), ("subdivide", fmlib.SubdivideOptions),
         ("fit", fmlib.FitOptions)]
if fmlib.has_typed():
    by_name = {s["name"]: s for s in st}
    for stage, cls in TYPED:
        o = cls.default()
        check(o.size == fmlib.ctypes.sizeof(cls), "%s size %d" % (cls.__name__, o.size))
        if stage not in by_name:
            continue
        for opt in by_name[stage]["options"]:
            member = {"target": "target_file"}.get(opt["name"], opt["name"])
            if not hasattr(o, member):
                check(stage == "subdivide" and member == "creases", "%s.%s" % (stage, member))
                continue
            value = getattr(o, member)
            if opt["type"] == "choice":
                value = cls.CHOICES[member][value]
            elif opt["type"] == "boolean":
                value = "true" if value else "false"
            elif opt["type"] == "text":
                value = (value or b"").decode()
            else:
                value = float(value)
            expected = float(opt["default"]) if opt["type"] in ("number", "integer") \
                else opt["default"]
            check(value == expected, "%s.%s default %r, registry %r" % (stage, member, value,
                                                                        expected))
    noisy = V + np.random.RandomState(2).uniform(-0.05, 0.05, V.shape) * [0, 0, 1]
    a, b = fmlib.Mesh(noisy, None, tris), fmlib.Mesh(noisy, None, tris)
    ra = fmlib.denoise(a, strength=0.3, boundary="free", preserve_volume=False)
    fmlib.run_stage(b, "denoise", strength=0.3, boundary="free", preserve_volume=False)
    check(np.array_equal(a.positions(), b.positions()), "fm_denoise equals fm_run_stage")
    check(ra.get("stage") == "denoise", "typed report")
    c = fmlib.Mesh(noisy, None, tris)
    r = fmlib.simplify_improve(c, simplify={"faces": 16}, improve={"fidelity": 0.2})
    check(c.info().face_count == 16 and r["stage"] == "simplify+improve",
          "simplify_improve: %d faces" % c.info().face_count)
    if fmlib.has_pipelines():
        # a pipeline file's JSON: what simplify_improve does, bit for bit
        d = fmlib.Mesh(noisy, None, tris)
        r = fmlib.run_pipeline(d, '{"stages": [{"stage": "simplify", "faces": 16}, '
                                  '{"stage": "improve", "fidelity": 0.2}]}')
        check(r["stage"] == "simplify+improve" and len(r.get("stages", [])) == 2 and
              np.array_equal(d.positions(), c.positions()),
              "run_pipeline equals simplify_improve")
        for text, expect in (('{"stages": [{"stage": "sharpen"}]}', "unknown stage 'sharpen'"),
                             ('{"stages": [{"stage": "fit"}]}', "needs a reference surface"),
                             ('{"stages": ', "invalid JSON")):
            try:
                fmlib.check_pipeline(text)
                check(False, "check_pipeline raises for %s" % text)
            except fmlib.FairmeshError as e:
                check(e.status == "FM_ERROR_INVALID_ARGUMENT" and expect in str(e), str(e))
        fmlib.check_pipeline('{"stages": [{"stage": "fit"}]}', with_reference=True)
    try:
        fmlib.denoise(a, boundary=5)
        check(False, "a bad enumeration value raises")
    except fmlib.FairmeshError as e:
        check(e.status == "FM_ERROR_INVALID_ARGUMENT" and "options->boundary is 5" in str(e),
              str(e))
    try:
        fmlib.denoise(a, strength=3.0)
        check(False, "an out-of-range value raises")
    except fmlib.FairmeshError as e:
        print("  message:", e)
        check(e.status == "FM_ERROR_INVALID_ARGUMENT" and "strength" in str(e), str(e))
    try:
        fmlib.typed_options(fmlib.DenoiseOptions, {"strenght": 1})
        check(False, "a misspelt member raises")
    except ValueError as e:
        check("strenght" in str(e), str(e))

print("%s" % ("OK" if not failures else "%d failures" % len(failures)))
sys.exit(1 if failures else 0)
