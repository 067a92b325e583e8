# ctypes bindings of the fairmesh C API (lib/include/fairmesh/fairmesh.h).
#
# Independent of Blender (plain Python 3 + numpy), so it is tested outside
# Blender too (tests/blender/test_bindings.py). Every struct mirrors the C
# header field by field; the library is told each struct's size, so a library
# newer than these bindings still accepts them.

import ctypes
import ctypes.util
import os

import numpy as np

# ------------------------------------------------------------------ constants

FM_OK = 0
STATUS_NAMES = {
    0: "FM_OK",
    1: "FM_ERROR_INVALID_ARGUMENT",
    2: "FM_ERROR_INPUT",
    3: "FM_ERROR_PROCESSING",
    4: "FM_ERROR_OUTPUT",
    5: "FM_ERROR_CANCELLED",
    6: "FM_ERROR_OUT_OF_MEMORY",
    7: "FM_ERROR_UNSUPPORTED",
    8: "FM_ERROR_INTERNAL",
}
FM_ERROR_CANCELLED = 5

DOMAIN_VERTEX = 0
DOMAIN_CORNER = 1

LAPLACIAN_WEIGHTS = {"uniform": 0, "cotangent": 1, "inverse_distance": 2, "mean_value": 3}
SOLVER_BACKENDS = {"automatic": 0, "cholmod": 1, "eigen_ldlt": 2, "conjugate_gradient": 3}
FREE_COMPONENTS_ERROR = 0
FREE_COMPONENTS_ANCHOR = 1
TERM_COUNT = 7

LIBRARY_NAME = "libfairmesh_c.so"

_size_t = ctypes.c_size_t
_i32 = ctypes.c_int32
_dbl = ctypes.c_double
_ptr = ctypes.c_void_p
PROGRESS_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_char_p, ctypes.c_double, ctypes.c_void_p)


class FairmeshError(RuntimeError):
    """A failed fairmesh call: `status` is the fm_status name, the message says why."""

    def __init__(self, status, message):
        self.status = STATUS_NAMES.get(status, "FM_ERROR_%d" % status)
        self.code = status
        super().__init__("%s: %s" % (self.status, message))


class Cancelled(FairmeshError):
    pass


# ------------------------------------------------------------------ structs


class _Versioned(ctypes.Structure):
    """A C struct whose first member is its size."""

    _init = None  # name of the fm_*_init function

    @classmethod
    def default(cls):
        s = cls()
        getattr(library(), cls._init)(ctypes.byref(s), ctypes.sizeof(cls))
        return s

    def as_dict(self):
        out = {}
        for name, kind in self._fields_:
            value = getattr(self, name)
            if hasattr(value, "__len__") and not isinstance(value, (bytes, str)):
                value = list(value)
            out[name] = value
        return out


class MeshInfo(_Versioned):
    _init = "fm_mesh_info_init"
    _fields_ = [
        ("size", _size_t),
        ("vertex_count", _size_t),
        ("face_count", _size_t),
        ("index_count", _size_t),
        ("uv_layer_count", _size_t),
        ("shape_count", _size_t),
        ("triangulated", _i32),
        ("has_normals", _i32),
        ("normal_domain", _i32),
        ("has_vertex_locks", _i32),
        ("connectivity_changes", _i32),
    ]


class LaplacianOptions(_Versioned):
    _init = "fm_laplacian_options_init"
    _fields_ = [
        ("size", _size_t),
        ("weights", _i32),
        ("boundary", _i32),
        ("cotangent_clamp", _dbl),
        ("clamp_negative", _i32),
    ]


class SolverOptions(_Versioned):
    _init = "fm_solver_options_init"
    _fields_ = [
        ("size", _size_t),
        ("backend", _i32),
        ("ordering", _i32),
        ("threads", _i32),
        ("auto_direct_limit", _i32),
        ("cg_tolerance", _dbl),
        ("cg_max_iterations", _i32),
        ("compute_energies", _i32),
    ]


class PrecomputeReport(_Versioned):
    _init = "fm_precompute_report_init"
    _fields_ = [
        ("size", _size_t),
        ("backend", _i32),
        ("supernodal", _i32),
        ("unknowns", _i32),
        ("components", _i32),
        ("anchored_components", _i32),
        ("factorizations", _i32),
        ("refactorizations", _i32),
        ("rows", _size_t),
        ("nnz_a", _size_t),
        ("nnz_system", _size_t),
        ("nnz_factor", _size_t),
        ("peak_memory_bytes", _size_t),
        ("factor_flops", _dbl),
        ("assembly_seconds", _dbl),
        ("analysis_seconds", _dbl),
        ("factorization_seconds", _dbl),
    ]


class Targets(_Versioned):
    _init = "fm_targets_init"
    _fields_ = [
        ("size", _size_t),
        ("reference", _ptr),
        ("vertex_count", _size_t),
        ("vertex_targets", _ptr),
        ("pin_targets", _ptr),
        ("laplacian_targets", _ptr),
        ("linear_targets", _ptr),
    ]


class SolveReport(_Versioned):
    _init = "fm_solve_report_init"
    _fields_ = [
        ("size", _size_t),
        ("residual", _dbl),
        ("iterations", _i32),
        ("converged", _i32),
        ("energy_before", _dbl * TERM_COUNT),
        ("energy_after", _dbl * TERM_COUNT),
        ("rhs_seconds", _dbl),
        ("solve_seconds", _dbl),
    ]


# ---- stages

BOUNDARY_MODES = {"fixed": 0, "free": 1, "smooth": 2}
SWITCH = {"auto": 0, "on": 1, "off": 2}


class DenoiseOptions(_Versioned):
    _init = "fm_denoise_options_init"
    _fields_ = [
        ("size", _size_t),
        ("strength", _dbl),
        ("lambda_", _dbl),
        ("mu", _dbl),
        ("weights", _i32),
        ("boundary", _i32),
        ("boundary_weight", _dbl),
        ("features", _i32),
        ("feature_angle", _dbl),
        ("normal_guided", _i32),
        ("normal_guided_iterations", _i32),
        ("threads", _i32),
    ]


class DenoiseReport(_Versioned):
    _init = "fm_denoise_report_init"
    _fields_ = [
        ("size", _size_t),
        ("lambda_", _dbl),
        ("mu", _dbl),
        ("crease_edges", _size_t),
        ("crease_vertices", _size_t),
        ("corners", _size_t),
        ("boundary_vertices", _size_t),
        ("pinned_vertices", _size_t),
        ("closed", _i32),
        ("normal_guided", _i32),
        ("shapes", _i32),
        ("volume_before", _dbl),
        ("volume_after", _dbl),
        ("mean_displacement", _dbl),
        ("max_displacement", _dbl),
        ("residual", _dbl),
        ("seconds", _dbl),
    ]


SIMPLIFY_TARGETS = {"ratio": 0, "faces": 1, "error": 2}
SHAPE_TARGETS = {"cotangent": 0, "uniform_normal": 1, "zero": 2}
PROJECTIONS = {"none": 0, "project": 1, "project_and_resolve": 2}


class SimplifyOptions(_Versioned):
    _init = "fm_simplify_options_init"
    _fields_ = [
        ("size", _size_t),
        ("target", _i32),
        ("ratio", _dbl),
        ("faces", _size_t),
        ("max_error", _dbl),
        ("lock_border", _i32),
        ("preserve_seams", _i32),
        ("max_normal_deviation", _dbl),
        ("min_angle", _dbl),
        ("max_valence", _i32),
        ("measure_error", _i32),
    ]


class SimplifyReport(_Versioned):
    _init = "fm_simplify_report_init"
    _fields_ = [
        ("size", _size_t),
        ("input_vertices", _size_t),
        ("input_faces", _size_t),
        ("output_vertices", _size_t),
        ("output_faces", _size_t),
        ("target_faces", _size_t),
        ("target_reached", _i32),
        ("collapses", _size_t),
        ("locked_vertices", _size_t),
        ("seam_edges", _size_t),
        ("hausdorff", _dbl),
        ("hausdorff_relative", _dbl),
        ("rms", _dbl),
        ("rms_relative", _dbl),
        ("diagonal", _dbl),
        ("seconds", _dbl),
    ]


class ImproveOptions(_Versioned):
    _init = "fm_improve_options_init"
    _fields_ = [
        ("size", _size_t),
        ("shape", _i32),
        ("fidelity", _dbl),
        ("density", _dbl),
        ("barycenter", _dbl),
        ("curve_fidelity", _dbl),
        ("feature_angle", _dbl),
        ("lock_border", _i32),
        ("slide_curves", _i32),
        ("projection", _i32),
        ("max_error_growth", _dbl),
        ("max_deviation", _dbl),
        ("repair_rounds", _i32),
        ("threads", _i32),
    ]


class ImproveReport(_Versioned):
    _init = "fm_improve_report_init"
    _fields_ = [
        ("size", _size_t),
        ("pinned", _size_t),
        ("curve_vertices", _size_t),
        ("crease_edges", _size_t),
        ("bad_faces_initial", _size_t),
        ("bad_faces_final", _size_t),
        ("restored_vertices", _size_t),
        ("repair_rounds", _i32),
        ("displacement_mean", _dbl),
        ("displacement_max", _dbl),
        ("projection_distance_max", _dbl),
        ("input_error", _dbl),
        ("output_error", _dbl),
        ("residual", _dbl),
        ("seconds", _dbl),
    ]


# ------------------------------------------------------------------ library

_lib = None
_lib_path = None

# (name, restype, argtypes); status-returning functions have restype _i32.
_SIGNATURES = [
    ("fm_version", ctypes.c_char_p, [ctypes.POINTER(ctypes.c_int)] * 3),
    ("fm_abi_version", ctypes.c_int, []),
    ("fm_capabilities", ctypes.c_char_p, []),
    ("fm_last_error_message", ctypes.c_char_p, []),
    ("fm_status_string", ctypes.c_char_p, [ctypes.c_int]),
    ("fm_mesh_create", _i32, [_ptr, _size_t, _ptr, _size_t, _ptr, _size_t, ctypes.POINTER(_ptr)]),
    ("fm_mesh_create_f", _i32, [_ptr, _size_t, _ptr, _size_t, _ptr, _size_t, ctypes.POINTER(_ptr)]),
    ("fm_mesh_clone", _i32, [_ptr, ctypes.POINTER(_ptr)]),
    ("fm_mesh_destroy", None, [_ptr]),
    ("fm_mesh_info_init", _i32, [_ptr, _size_t]),
    ("fm_mesh_get_info", _i32, [_ptr, _ptr]),
    ("fm_mesh_set_positions", _i32, [_ptr, _ptr, _size_t]),
    ("fm_mesh_get_positions", _i32, [_ptr, _ptr, _size_t]),
    ("fm_mesh_get_faces", _i32, [_ptr, _ptr, _size_t, _ptr, _size_t]),
    ("fm_mesh_add_uvs", _i32, [_ptr, _ptr, _size_t, ctypes.c_int, ctypes.POINTER(_size_t)]),
    ("fm_mesh_add_uvs_f", _i32, [_ptr, _ptr, _size_t, ctypes.c_int, ctypes.POINTER(_size_t)]),
    ("fm_mesh_get_uvs", _i32, [_ptr, _size_t, _ptr, _size_t]),
    ("fm_mesh_get_uvs_f", _i32, [_ptr, _size_t, _ptr, _size_t]),
    ("fm_mesh_get_uv_domain", _i32, [_ptr, _size_t, ctypes.POINTER(ctypes.c_int)]),
    ("fm_mesh_set_normals", _i32, [_ptr, _ptr, _size_t, ctypes.c_int]),
    ("fm_mesh_compute_normals", _i32, [_ptr, ctypes.c_int, _ptr, _size_t]),
    ("fm_mesh_add_shape", _i32, [_ptr, _ptr, _size_t, ctypes.POINTER(_size_t)]),
    ("fm_mesh_get_shape", _i32, [_ptr, _size_t, _ptr, _size_t]),
    ("fm_mesh_set_vertex_locks", _i32, [_ptr, _ptr, _size_t]),
    ("fm_mesh_set_face_groups", _i32, [_ptr, _ptr, _size_t]),
    ("fm_mesh_get_vertex_origin", _i32, [_ptr, _ptr, _size_t]),
    ("fm_mesh_get_face_origin", _i32, [_ptr, _ptr, _size_t]),
    ("fm_mesh_get_corner_origin", _i32, [_ptr, _ptr, _size_t]),
    ("fm_mesh_transfer_vertex_data", _i32, [_ptr, _ptr, _size_t, _size_t, _ptr, _size_t]),
    ("fm_laplacian_options_init", _i32, [_ptr, _size_t]),
    ("fm_solver_options_init", _i32, [_ptr, _size_t]),
    ("fm_precompute_report_init", _i32, [_ptr, _size_t]),
    ("fm_targets_init", _i32, [_ptr, _size_t]),
    ("fm_solve_report_init", _i32, [_ptr, _size_t]),
    ("fm_problem_create", _i32, [_size_t, ctypes.POINTER(_ptr)]),
    ("fm_problem_destroy", None, [_ptr]),
    ("fm_problem_set_laplacian", _i32, [_ptr, _ptr, _ptr]),
    ("fm_problem_add_vertex_constraints", _i32, [_ptr, _ptr, _size_t, _ptr, _dbl]),
    ("fm_problem_add_face_constraints", _i32, [_ptr, _ptr, _size_t, _ptr, _dbl]),
    ("fm_problem_add_mesh_face_constraints", _i32, [_ptr, _ptr, _dbl]),
    ("fm_problem_add_edge_constraints", _i32, [_ptr, _ptr, _size_t, _ptr, _dbl]),
    ("fm_problem_add_pins", _i32, [_ptr, _ptr, _size_t]),
    ("fm_problem_set_free_components", _i32, [_ptr, ctypes.c_int, _dbl]),
    ("fm_problem_set_solver_options", _i32, [_ptr, _ptr]),
    ("fm_problem_set_weights", _i32, [_ptr, ctypes.c_int, _ptr, _size_t]),
    ("fm_problem_precompute", _i32, [_ptr, PROGRESS_FN, _ptr, _ptr]),
    ("fm_problem_get_precompute_report", _i32, [_ptr, _ptr]),
    ("fm_problem_solve", _i32, [_ptr, _ptr, _ptr, _size_t, PROGRESS_FN, _ptr, _ptr]),
    ("fm_problem_solve_batch", _i32, [_ptr, _ptr, _size_t, _ptr, _size_t, PROGRESS_FN, _ptr, _ptr]),
]

# Stage functions: optional (an older library may lack some); see has_stage().
_STAGE_SIGNATURES = [
    ("fm_denoise_options_init", _i32, [_ptr, _size_t]),
    ("fm_denoise_report_init", _i32, [_ptr, _size_t]),
    ("fm_denoise", _i32, [_ptr, _ptr, PROGRESS_FN, _ptr, _ptr]),
    ("fm_simplify_options_init", _i32, [_ptr, _size_t]),
    ("fm_simplify_report_init", _i32, [_ptr, _size_t]),
    ("fm_simplify", _i32, [_ptr, _ptr, PROGRESS_FN, _ptr, _ptr]),
    ("fm_improve_options_init", _i32, [_ptr, _size_t]),
    ("fm_improve_report_init", _i32, [_ptr, _size_t]),
    ("fm_improve", _i32, [_ptr, _ptr, _ptr, PROGRESS_FN, _ptr, _ptr]),
]


def candidate_paths(explicit=None):
    """Where the library is looked for, in order."""
    paths = []
    if explicit:
        paths.append(explicit)
    env = os.environ.get("FAIRMESH_C_LIBRARY")
    if env:
        paths.append(env)
    here = os.path.dirname(os.path.abspath(__file__))
    paths.append(os.path.join(here, "lib", LIBRARY_NAME))
    paths.append(os.path.join(here, LIBRARY_NAME))
    found = ctypes.util.find_library("fairmesh_c")
    if found:
        paths.append(found)
    return paths


def load(explicit=None):
    """Loads libfairmesh_c (explicit path, $FAIRMESH_C_LIBRARY, next to this
    file, then the system). Raises OSError listing what was tried."""
    global _lib, _lib_path
    tried = []
    for path in candidate_paths(explicit):
        if os.path.isdir(path):
            path = os.path.join(path, LIBRARY_NAME)
        if os.sep in path and not os.path.exists(path):
            tried.append(path + " (missing)")
            continue
        if _lib is not None and _lib_path == path:
            return _lib
        try:
            lib = ctypes.CDLL(path)
        except OSError as e:
            tried.append("%s (%s)" % (path, e))
            continue
        for name, restype, argtypes in _SIGNATURES:
            fn = getattr(lib, name)
            fn.restype = restype
            fn.argtypes = argtypes
        for name, restype, argtypes in _STAGE_SIGNATURES:
            fn = getattr(lib, name, None)
            if fn is not None:
                fn.restype = restype
                fn.argtypes = argtypes
        _lib, _lib_path = lib, path
        return lib
    raise OSError("fairmesh: cannot load %s; tried: %s" % (LIBRARY_NAME, "; ".join(tried)))


def library():
    return _lib if _lib is not None else load()


def library_path():
    return _lib_path


def unload():
    """Forgets the loaded library (the next call loads again, e.g. from a new path)."""
    global _lib, _lib_path
    _lib, _lib_path = None, None


def version():
    return library().fm_version(None, None, None).decode()


def capabilities():
    return library().fm_capabilities().decode().split(",")


def has_stage(name):
    try:
        return name in capabilities()
    except OSError:
        return False


def check(status):
    if status != FM_OK:
        message = library().fm_last_error_message().decode(errors="replace")
        if status == FM_ERROR_CANCELLED:
            raise Cancelled(status, message)
        raise FairmeshError(status, message)


def _p(array):
    """ctypes pointer to a contiguous numpy array (or None)."""
    if array is None:
        return None
    return array.ctypes.data_as(_ptr)


def _f64(a, shape_tail=None):
    a = np.ascontiguousarray(a, dtype=np.float64)
    return a


def _u32(a):
    return np.ascontiguousarray(a, dtype=np.uint32)


class Progress:
    """Wraps a Python callable(phase, fraction) -> bool (True = cancel) as a C
    callback. Keep the object alive for the duration of the call."""

    def __init__(self, callback=None):
        self._callback = callback
        self.error = None
        if callback is None:
            self.c = PROGRESS_FN()
        else:

            def trampoline(phase, fraction, _user):
                try:
                    return 1 if self._callback(phase.decode(), fraction) else 0
                except Exception as e:  # never let a Python exception cross C
                    self.error = e
                    return 1

            self.c = PROGRESS_FN(trampoline)


# ------------------------------------------------------------------ mesh


class Mesh:
    """An fm_mesh: positions #V x 3, polygon faces, UV layers, shapes, locks."""

    def __init__(self, positions, face_sizes, indices, _handle=None):
        lib = library()
        if _handle is not None:
            self._h = _handle
            return
        V = _f64(positions).reshape(-1)
        sizes = None if face_sizes is None else _u32(face_sizes)
        idx = _u32(indices)
        face_count = len(idx) // 3 if sizes is None else len(sizes)
        h = _ptr()
        check(lib.fm_mesh_create(_p(V), len(V) // 3, _p(sizes), face_count, _p(idx), len(idx),
                                 ctypes.byref(h)))
        self._h = h

    @classmethod
    def from_float32(cls, positions, face_sizes, indices):
        lib = library()
        V = np.ascontiguousarray(positions, dtype=np.float32).reshape(-1)
        sizes = None if face_sizes is None else _u32(face_sizes)
        idx = _u32(indices)
        face_count = len(idx) // 3 if sizes is None else len(sizes)
        h = _ptr()
        check(lib.fm_mesh_create_f(_p(V), len(V) // 3, _p(sizes), face_count, _p(idx), len(idx),
                                   ctypes.byref(h)))
        return cls(None, None, None, _handle=h)

    def __del__(self):
        h = getattr(self, "_h", None)
        if h and _lib is not None:
            _lib.fm_mesh_destroy(h)
            self._h = None

    @property
    def handle(self):
        return self._h

    def clone(self):
        h = _ptr()
        check(library().fm_mesh_clone(self._h, ctypes.byref(h)))
        return Mesh(None, None, None, _handle=h)

    def info(self):
        info = MeshInfo.default()
        check(library().fm_mesh_get_info(self._h, ctypes.byref(info)))
        return info

    @property
    def vertex_count(self):
        return self.info().vertex_count

    def positions(self):
        n = self.info().vertex_count
        out = np.empty((n, 3), np.float64)
        check(library().fm_mesh_get_positions(self._h, _p(out), n))
        return out

    def set_positions(self, V):
        V = _f64(V).reshape(-1)
        check(library().fm_mesh_set_positions(self._h, _p(V), len(V) // 3))

    def faces(self):
        """(face_sizes, indices) as uint32 arrays."""
        info = self.info()
        sizes = np.empty(info.face_count, np.uint32)
        idx = np.empty(info.index_count, np.uint32)
        check(library().fm_mesh_get_faces(self._h, _p(sizes), len(sizes), _p(idx), len(idx)))
        return sizes, idx

    def add_uvs(self, uvs, domain=DOMAIN_CORNER):
        uv = np.ascontiguousarray(uvs, dtype=np.float32).reshape(-1)
        index = _size_t()
        check(library().fm_mesh_add_uvs_f(self._h, _p(uv), len(uv) // 2, domain,
                                          ctypes.byref(index)))
        return index.value

    def uvs(self, layer):
        d = ctypes.c_int()
        check(library().fm_mesh_get_uv_domain(self._h, layer, ctypes.byref(d)))
        info = self.info()
        n = info.vertex_count if d.value == DOMAIN_VERTEX else info.index_count
        out = np.empty((n, 2), np.float32)
        check(library().fm_mesh_get_uvs_f(self._h, layer, _p(out), n))
        return out

    def set_normals(self, normals, domain):
        if normals is None:
            check(library().fm_mesh_set_normals(self._h, None, 0, domain))
            return
        N = _f64(normals).reshape(-1)
        check(library().fm_mesh_set_normals(self._h, _p(N), len(N) // 3, domain))

    def compute_normals(self, domain=DOMAIN_VERTEX):
        info = self.info()
        n = info.vertex_count if domain == DOMAIN_VERTEX else info.index_count
        out = np.empty((n, 3), np.float64)
        check(library().fm_mesh_compute_normals(self._h, domain, _p(out), n))
        return out

    def add_shape(self, positions):
        S = _f64(positions).reshape(-1)
        index = _size_t()
        check(library().fm_mesh_add_shape(self._h, _p(S), len(S) // 3, ctypes.byref(index)))
        return index.value

    def shape(self, index):
        n = self.info().vertex_count
        out = np.empty((n, 3), np.float64)
        check(library().fm_mesh_get_shape(self._h, index, _p(out), n))
        return out

    def set_vertex_locks(self, locked):
        if locked is None:
            check(library().fm_mesh_set_vertex_locks(self._h, None, 0))
            return
        L = np.ascontiguousarray(locked, dtype=np.uint8)
        check(library().fm_mesh_set_vertex_locks(self._h, _p(L), len(L)))

    def set_face_groups(self, groups):
        if groups is None:
            check(library().fm_mesh_set_face_groups(self._h, None, 0))
            return
        g = np.ascontiguousarray(groups, dtype=np.int32)
        check(library().fm_mesh_set_face_groups(self._h, _p(g), len(g)))

    def _origin(self, fn, count):
        out = np.empty(count, np.int32)
        check(getattr(library(), fn)(self._h, _p(out), count))
        return out

    def vertex_origin(self):
        return self._origin("fm_mesh_get_vertex_origin", self.info().vertex_count)

    def face_origin(self):
        return self._origin("fm_mesh_get_face_origin", self.info().face_count)

    def corner_origin(self):
        return self._origin("fm_mesh_get_corner_origin", self.info().index_count)

    def transfer_vertex_data(self, source, created_vertex_count):
        """Maps per-vertex data of the mesh as created (rows = created
        vertices) to the current vertices."""
        src = _f64(source)
        components = 1 if src.ndim == 1 else src.shape[1]
        n = self.info().vertex_count
        out = np.empty((n, components), np.float64)
        check(library().fm_mesh_transfer_vertex_data(self._h, _p(src), created_vertex_count,
                                                     components, _p(out), n))
        return out.reshape(-1) if src.ndim == 1 else out


def _apply(struct, values):
    for key, value in (values or {}).items():
        name = key + "_" if key == "lambda" else key
        if not hasattr(struct, name):
            raise KeyError("unknown option %r of %s" % (key, type(struct).__name__))
        setattr(struct, name, value)
    return struct


def _call_stage(fn, mesh, options, report, progress, *extra):
    pr = Progress(progress)
    status = getattr(library(), fn)(mesh.handle, *extra, ctypes.byref(options), pr.c, None,
                                    ctypes.byref(report))
    if pr.error is not None:
        raise pr.error
    check(status)
    return report


def denoise(mesh, progress=None, **options):
    """Denoises `mesh` in place; options are fm_denoise_options fields (e.g.
    strength=0.5, boundary=BOUNDARY_MODES["fixed"]). Returns the report."""
    o = _apply(DenoiseOptions.default(), options)
    return _call_stage("fm_denoise", mesh, o, DenoiseReport.default(), progress)


def simplify(mesh, progress=None, **options):
    """Simplifies `mesh` in place (fm_simplify_options fields, e.g. ratio=0.25)."""
    o = _apply(SimplifyOptions.default(), options)
    return _call_stage("fm_simplify", mesh, o, SimplifyReport.default(), progress)


def improve(mesh, reference=None, progress=None, **options):
    """Improves `mesh` in place; `reference` (an fmlib.Mesh or None) is the
    surface to stay on, e.g. a clone taken before simplify()."""
    o = _apply(ImproveOptions.default(), options)
    ref = reference.handle if reference is not None else None
    return _call_stage("fm_improve", mesh, o, ImproveReport.default(), progress, ref)


# ------------------------------------------------------------------ optimizer


class Problem:
    """An fm_problem: the factor-once, solve-many least-squares system."""

    def __init__(self, vertex_count):
        self.vertex_count = vertex_count
        h = _ptr()
        check(library().fm_problem_create(vertex_count, ctypes.byref(h)))
        self._h = h

    def __del__(self):
        h = getattr(self, "_h", None)
        if h and _lib is not None:
            _lib.fm_problem_destroy(h)
            self._h = None

    def set_laplacian(self, mesh, weights="uniform"):
        o = LaplacianOptions.default()
        o.weights = LAPLACIAN_WEIGHTS[weights]
        check(library().fm_problem_set_laplacian(self._h, mesh.handle, ctypes.byref(o)))

    def add_vertex_constraints(self, vertices, weight=1.0, weights=None):
        v = _u32(vertices)
        w = None if weights is None else _f64(weights)
        check(library().fm_problem_add_vertex_constraints(self._h, _p(v), len(v), _p(w), weight))

    def add_face_constraints(self, triangles, weight=1.0):
        t = _u32(triangles).reshape(-1)
        check(library().fm_problem_add_face_constraints(self._h, _p(t), len(t) // 3, None, weight))

    def add_mesh_face_constraints(self, mesh, weight):
        check(library().fm_problem_add_mesh_face_constraints(self._h, mesh.handle, weight))

    def add_pins(self, vertices):
        v = _u32(vertices)
        check(library().fm_problem_add_pins(self._h, _p(v), len(v)))

    def set_free_components(self, anchor, anchor_weight=1e-4):
        mode = FREE_COMPONENTS_ANCHOR if anchor else FREE_COMPONENTS_ERROR
        check(library().fm_problem_set_free_components(self._h, mode, anchor_weight))

    def set_solver(self, backend="automatic", threads=0):
        o = SolverOptions.default()
        o.backend = SOLVER_BACKENDS[backend]
        o.threads = threads
        check(library().fm_problem_set_solver_options(self._h, ctypes.byref(o)))

    def precompute(self, progress=None):
        report = PrecomputeReport.default()
        pr = Progress(progress)
        status = library().fm_problem_precompute(self._h, pr.c, None, ctypes.byref(report))
        if pr.error is not None:
            raise pr.error
        check(status)
        return report

    def report(self):
        report = PrecomputeReport.default()
        check(library().fm_problem_get_precompute_report(self._h, ctypes.byref(report)))
        return report

    def solve(self, reference, pin_targets=None, vertex_targets=None, progress=None):
        """Returns (#V x 3 positions, SolveReport)."""
        out, reports = self.solve_batch([reference], [pin_targets], [vertex_targets], progress)
        return out[0], reports[0]

    def solve_batch(self, references, pin_targets=None, vertex_targets=None, progress=None):
        """Solves several target sets with one factorization."""
        k = len(references)
        pin_targets = pin_targets or [None] * k
        vertex_targets = vertex_targets or [None] * k
        keep = []
        targets = (Targets * k)()
        for i in range(k):
            check(library().fm_targets_init(ctypes.byref(targets[i]), ctypes.sizeof(Targets)))
            ref = _f64(references[i]).reshape(-1)
            keep.append(ref)
            targets[i].reference = _p(ref)
            targets[i].vertex_count = len(ref) // 3
            if pin_targets[i] is not None:
                pt = _f64(pin_targets[i]).reshape(-1)
                keep.append(pt)
                targets[i].pin_targets = _p(pt)
            if vertex_targets[i] is not None:
                vt = _f64(vertex_targets[i]).reshape(-1)
                keep.append(vt)
                targets[i].vertex_targets = _p(vt)
        reports = (SolveReport * k)()
        for i in range(k):
            check(library().fm_solve_report_init(ctypes.byref(reports[i]), ctypes.sizeof(SolveReport)))
        out = np.empty((k, self.vertex_count, 3), np.float64)
        pr = Progress(progress)
        status = library().fm_problem_solve_batch(self._h, targets, k, _p(out), self.vertex_count,
                                                  pr.c, None, reports)
        if pr.error is not None:
            raise pr.error
        check(status)
        return out, list(reports)
