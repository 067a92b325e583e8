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
        self.message = message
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


# ---- stages (generic: every stage of the library's registry)

OPTION_TYPES = {0: "boolean", 1: "integer", 2: "number", 3: "choice", 4: "text"}


class OptionSpec(_Versioned):
    _init = "fm_option_spec_init"
    _fields_ = [
        ("size", _size_t),
        ("name", ctypes.c_char_p),
        ("type", _i32),
        ("help", ctypes.c_char_p),
        ("default_value", ctypes.c_char_p),
        ("min", _dbl),
        ("max", _dbl),
        ("min_exclusive", _i32),
        ("choices", ctypes.c_char_p),
    ]


class StageInfo(_Versioned):
    _init = "fm_stage_info_init"
    _fields_ = [
        ("size", _size_t),
        ("name", ctypes.c_char_p),
        ("summary", ctypes.c_char_p),
        ("option_count", _size_t),
        ("changes_connectivity", _i32),
    ]


# ---- typed stage calls (fm_denoise, fm_simplify, ...; fairmesh.h "typed
# stage calls"). Enumeration members take the option's choice names here
# (CHOICES: name -> the C constant, in the header's order).

_i64 = ctypes.c_int64


class DenoiseOptions(_Versioned):
    _init = "fm_denoise_options_init"
    _fields_ = [
        ("size", _size_t),
        ("strength", _dbl),
        ("lambda", _dbl),
        ("mu", _dbl),
        ("crease_weight", _dbl),
        ("features", _i32),
        ("feature_angle", _dbl),
        ("normal_guided", _i32),
        ("normal_guided_iterations", _i32),
        ("boundary", _i32),
        ("weights", _i32),
        ("preserve_volume", _i32),
        ("pin_corners", _i32),
        ("adaptive_lambda", _i32),
        ("noise_budget", _dbl),
        ("fold_guard", _i32),
        ("normal_displacement", _i32),
        ("tangential_limit", _dbl),
        ("max_move", _dbl),
    ]
    CHOICES = {
        "features": ["auto", "off"],
        "normal_guided": ["auto", "on", "off"],
        "boundary": ["fixed", "free", "smooth"],
        "weights": ["uniform", "cotangent", "inverse_distance", "mean_value"],
    }
    BOOLEANS = ("preserve_volume", "pin_corners", "adaptive_lambda", "fold_guard",
                "normal_displacement")


class SimplifyOptions(_Versioned):
    _init = "fm_simplify_options_init"
    _fields_ = [
        ("size", _size_t),
        ("ratio", _dbl),
        ("faces", _i64),
        ("max_error", _dbl),
        ("lock_border", _i32),
        ("preserve_seams", _i32),
        ("max_normal_deviation", _dbl),
        ("min_angle", _dbl),
        ("max_valence", _i32),
        ("flip_angle", _dbl),
        ("flip_tolerance", _dbl),
        ("flip_error_growth", _dbl),
        ("crease_refine", _i32),
        ("crease_angle", _dbl),
        ("crease_aspect", _dbl),
        ("normals", _i32),
        ("normal_angle", _dbl),
        ("remesh_iterations", _i32),
        ("remesh_error_growth", _dbl),
        ("measure_error", _i32),
        ("max_distance", _dbl),
    ]
    CHOICES = {"normals": ["auto", "keep", "recompute"]}
    BOOLEANS = ("lock_border", "preserve_seams", "crease_refine", "measure_error")


class ImproveOptions(_Versioned):
    _init = "fm_improve_options_init"
    _fields_ = [
        ("size", _size_t),
        ("shape", _i32),
        ("fidelity", _dbl),
        ("curve_fidelity", _dbl),
        ("barycenter", _dbl),
        ("density", _dbl),
        ("feature_angle", _dbl),
        ("lock_border", _i32),
        ("slide_curves", _i32),
        ("projection", _i32),
        ("max_error_growth", _dbl),
        ("max_deviation", _dbl),
        ("repair_rounds", _i32),
        ("normals", _i32),
        ("normal_angle", _dbl),
        ("polish", _i32),
        ("polish_angle", _dbl),
        ("polish_ratio", _dbl),
    ]
    CHOICES = {
        "shape": ["uniform_normal", "cotangent", "zero"],
        "projection": ["none", "project", "project_and_resolve"],
        "normals": ["auto", "keep", "recompute"],
    }
    BOOLEANS = ("lock_border", "slide_curves", "polish")


_SCHEMES = ["auto", "loop", "catmark", "bilinear"]
_BOUNDARIES = ["none", "edge-only", "edge-and-corner"]


class SubdivideOptions(_Versioned):
    _init = "fm_subdivide_options_init"
    _fields_ = [
        ("size", _size_t),
        ("levels", _i32),
        ("scheme", _i32),
        ("mode", _i32),
        ("boundary", _i32),
        ("fvar", _i32),
        ("crease_method", _i32),
        ("smooth_triangles", _i32),
        ("weld", _i32),
        ("max_faces", _i64),
        ("weights", _i32),
        ("pins", _i32),
        ("control_weight", _dbl),
        ("barycenter_weight", _dbl),
        ("reference_weight", _dbl),
        ("feature_curves", _i32),
        ("triangulate", _i32),
        ("fairness", _i32),
        ("boundary_corner_angle", _dbl),
        ("hard_edge_angle", _dbl),
    ]
    CHOICES = {
        "scheme": _SCHEMES,
        "mode": ["limit", "refined", "interpolate", "approximate"],
        "boundary": _BOUNDARIES,
        "fvar": ["none", "corners-only", "corners-plus1", "corners-plus2", "boundaries", "all"],
        "crease_method": ["uniform", "chaikin"],
        "weights": ["uniform", "cotangent", "inverse_distance", "mean_value"],
        "pins": ["hard", "soft"],
        "fairness": ["displacement", "position"],
    }
    BOOLEANS = ("smooth_triangles", "weld", "feature_curves", "triangulate")


class FitOptions(_Versioned):
    _init = "fm_fit_options_init"
    _fields_ = [
        ("size", _size_t),
        ("target_file", ctypes.c_char_p),
        ("levels", _i32),
        ("scheme", _i32),
        ("boundary", _i32),
        ("surface", _i32),
        ("smoothness", _dbl),
        ("keep_shape", _i32),
        ("iterations", _i32),
        ("tolerance", _dbl),
        ("max_distance", _dbl),
        ("output", _i32),
        ("two_sided", _i32),
        ("target_weight", _dbl),
        ("surface_levels", _i32),
    ]
    CHOICES = {
        "scheme": _SCHEMES,
        "boundary": _BOUNDARIES,
        "surface": ["limit", "refined"],
        "output": ["cage", "surface"],
    }
    BOOLEANS = ("keep_shape", "two_sided")


def typed_options(cls, options):
    """A typed options struct: the library's defaults, then `options` (a dict;
    enumerations by choice name or constant, booleans as bool). Unknown names
    raise ValueError."""
    o = cls.default()
    names = {name for name, _ in cls._fields_} - {"size"}
    for key, value in (options or {}).items():
        if key not in names:
            raise ValueError("%s has no member %r (members: %s)" % (
                cls.__name__, key, ", ".join(sorted(names))))
        if key in cls.CHOICES and isinstance(value, str):
            if value not in cls.CHOICES[key]:
                raise ValueError("%s.%s: %r is not one of %s" % (
                    cls.__name__, key, value, ", ".join(cls.CHOICES[key])))
            value = cls.CHOICES[key].index(value)
        elif key in cls.BOOLEANS:
            value = 1 if value else 0
        elif isinstance(value, str):
            value = value.encode()
        setattr(o, key, value)
    return o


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
    ("fm_mesh_get_face_groups", _i32, [_ptr, _ptr, _size_t]),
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
    ("fm_stage_count", _size_t, []),
    ("fm_stage_name", _i32, [_size_t, ctypes.POINTER(ctypes.c_char_p)]),
    ("fm_option_spec_init", _i32, [_ptr, _size_t]),
    ("fm_stage_info_init", _i32, [_ptr, _size_t]),
    ("fm_stage_get_info", _i32, [ctypes.c_char_p, _ptr]),
    ("fm_stage_option", _i32, [ctypes.c_char_p, _size_t, _ptr]),
    ("fm_run_stage", _i32, [_ptr, ctypes.c_char_p, ctypes.c_char_p, PROGRESS_FN, _ptr]),
    ("fm_mesh_get_stage_report", _i32, [_ptr, ctypes.c_char_p, _size_t, ctypes.POINTER(_size_t)]),
    ("fm_mesh_get_stage_metric", _i32, [_ptr, ctypes.c_char_p, ctypes.POINTER(_dbl)]),
]

# The typed stage calls (libraries since the typed API; checked with has_typed()).
_TYPED_SIGNATURES = [
    ("fm_denoise_options_init", _i32, [_ptr, _size_t]),
    ("fm_simplify_options_init", _i32, [_ptr, _size_t]),
    ("fm_improve_options_init", _i32, [_ptr, _size_t]),
    ("fm_subdivide_options_init", _i32, [_ptr, _size_t]),
    ("fm_fit_options_init", _i32, [_ptr, _size_t]),
    ("fm_denoise", _i32, [_ptr, _ptr, PROGRESS_FN, _ptr]),
    ("fm_simplify", _i32, [_ptr, _ptr, PROGRESS_FN, _ptr]),
    ("fm_improve", _i32, [_ptr, _ptr, _ptr, PROGRESS_FN, _ptr]),
    ("fm_simplify_improve", _i32, [_ptr, _ptr, _ptr, PROGRESS_FN, _ptr]),
    ("fm_subdivide", _i32, [_ptr, _ptr, PROGRESS_FN, _ptr]),
    ("fm_fit", _i32, [_ptr, _ptr, _ptr, PROGRESS_FN, _ptr]),
    # pipelines (libraries since fm_run_pipeline; checked with has_pipelines())
    ("fm_run_pipeline", _i32, [_ptr, ctypes.c_char_p, _ptr, PROGRESS_FN, _ptr]),
    ("fm_check_pipeline", _i32, [ctypes.c_char_p, _i32]),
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
        for name, restype, argtypes in _TYPED_SIGNATURES:
            fn = getattr(lib, name, None)  # absent in libraries before the typed API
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

    def face_groups(self):
        out = np.empty(self.info().face_count, np.int32)
        check(library().fm_mesh_get_face_groups(self._h, _p(out), len(out)))
        return out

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


def _text(b):
    return b.decode() if b is not None else ""


def stages():
    """The library's stages, in registry order: a list of dicts with name,
    summary, changes_connectivity and options (each: name, type, help,
    default (as text), min, max, min_exclusive, choices (list))."""
    lib = library()
    out = []
    for i in range(lib.fm_stage_count()):
        name = ctypes.c_char_p()
        check(lib.fm_stage_name(i, ctypes.byref(name)))
        info = StageInfo.default()
        check(lib.fm_stage_get_info(name.value, ctypes.byref(info)))
        options = []
        for k in range(info.option_count):
            spec = OptionSpec.default()
            check(lib.fm_stage_option(name.value, k, ctypes.byref(spec)))
            options.append(dict(
                name=_text(spec.name), type=OPTION_TYPES.get(spec.type, "text"),
                help=_text(spec.help), default=_text(spec.default_value), min=spec.min,
                max=spec.max, min_exclusive=bool(spec.min_exclusive),
                choices=[c for c in _text(spec.choices).split(",") if c]))
        out.append(dict(name=_text(info.name), summary=_text(info.summary),
                        changes_connectivity=bool(info.changes_connectivity), options=options))
    return out


def has_stage(name):
    """True when the library provides stage `name` ("optimizer" is the core solver)."""
    try:
        return name in capabilities()
    except OSError:
        return False


def format_options(options):
    """{"strength": 0.3, "keep": True} -> "strength=0.3,keep=true" (fm_run_stage syntax)."""
    items = []
    for key, value in (options or {}).items():
        if isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, float):
            value = repr(value)
        value = str(value)
        if "," in value or "=" in value:
            raise ValueError("option %s: the value %r may not contain ',' or '='" % (key, value))
        items.append("%s=%s" % (key, value))
    return ",".join(items)


def has_typed():
    """True when the library has the typed stage calls (fm_denoise, ...)."""
    return hasattr(library(), "fm_simplify_improve")


def stage_report(mesh):
    """The last stage report of `mesh` as a dict ({} before any run)."""
    import json

    lib = library()
    n = _size_t()
    check(lib.fm_mesh_get_stage_report(mesh.handle, None, 0, ctypes.byref(n)))
    buf = ctypes.create_string_buffer(n.value + 1)
    check(lib.fm_mesh_get_stage_report(mesh.handle, buf, n.value + 1, None))
    return json.loads(buf.value.decode()) if n.value else {}


def _typed_call(fn, mesh, args, progress):
    pr = Progress(progress)
    status = fn(mesh.handle, *args, pr.c, None)
    if pr.error is not None:
        raise pr.error
    check(status)
    return stage_report(mesh)


def denoise(mesh, progress=None, **options):
    """fm_denoise with DenoiseOptions members as keywords; returns the report."""
    o = typed_options(DenoiseOptions, options)
    return _typed_call(library().fm_denoise, mesh, [ctypes.byref(o)], progress)


def simplify(mesh, progress=None, **options):
    o = typed_options(SimplifyOptions, options)
    return _typed_call(library().fm_simplify, mesh, [ctypes.byref(o)], progress)


def improve(mesh, reference=None, progress=None, **options):
    """fm_improve; `reference` (an fmlib.Mesh or None) bounds the error."""
    o = typed_options(ImproveOptions, options)
    ref = reference.handle if reference is not None else None
    return _typed_call(library().fm_improve, mesh, [ref, ctypes.byref(o)], progress)


def simplify_improve(mesh, simplify=None, improve=None, progress=None):
    """fm_simplify_improve: simplify (dict of SimplifyOptions members), then
    improve (dict of ImproveOptions members) against the mesh before
    simplification, committed together."""
    s = typed_options(SimplifyOptions, simplify)
    i = typed_options(ImproveOptions, improve)
    return _typed_call(library().fm_simplify_improve, mesh, [ctypes.byref(s), ctypes.byref(i)],
                       progress)


def subdivide(mesh, progress=None, **options):
    o = typed_options(SubdivideOptions, options)
    return _typed_call(library().fm_subdivide, mesh, [ctypes.byref(o)], progress)


def fit(mesh, target=None, progress=None, **options):
    """fm_fit: fits the cage `mesh` to `target` (an fmlib.Mesh in the same
    coordinates) or to the file target_file=PATH."""
    o = typed_options(FitOptions, options)
    t = target.handle if target is not None else None
    return _typed_call(library().fm_fit, mesh, [t, ctypes.byref(o)], progress)


def run_stage(mesh, stage, progress=None, **options):
    """Runs registered stage `stage` on `mesh` in place with the given options
    (checked by the library: unknown names, types and ranges raise
    FairmeshError). Returns the stage's report as a dict (stage, seconds,
    metrics, notes, warnings)."""
    lib = library()
    pr = Progress(progress)
    status = lib.fm_run_stage(mesh.handle, stage.encode(), format_options(options).encode(),
                              pr.c, None)
    if pr.error is not None:
        raise pr.error
    check(status)
    return stage_report(mesh)


def has_pipelines():
    """True when the library runs pipeline files (fm_run_pipeline)."""
    return hasattr(library(), "fm_run_pipeline")


def check_pipeline(pipeline_json, with_reference=False):
    """fm_check_pipeline: raises FairmeshError naming what is wrong with the
    pipeline (JSON text of a `fairmesh run` pipeline file)."""
    check(library().fm_check_pipeline(pipeline_json.encode(), 1 if with_reference else 0))


def run_pipeline(mesh, pipeline_json, reference=None, progress=None):
    """fm_run_pipeline: runs the stages of a pipeline file's JSON on `mesh`
    (committed together); `reference` (an fmlib.Mesh or None) is the surface
    improve/fit use before any connectivity change. Returns the report."""
    ref = reference.handle if reference is not None else None
    return _typed_call(library().fm_run_pipeline, mesh, [pipeline_json.encode(), ref], progress)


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
