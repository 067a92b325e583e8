/*
 * fairmesh C API: a flat C ABI over the fairmesh C++ library for DCC hosts
 * (Blender, Maya, Houdini, game engines) and foreign-function interfaces
 * (ctypes, cffi, P/Invoke). Plain C99; every symbol is prefixed fm_.
 *
 * Conventions
 * - Every fallible function returns an fm_status (FM_OK = 0). On failure a
 *   one-line message is available from fm_last_error_message() in the calling
 *   thread until that thread's next fallible call; on success the message is
 *   cleared. No C++ exception ever crosses this boundary.
 * - Handles (fm_mesh, fm_problem) are opaque and owned by the caller; destroy
 *   them with fm_mesh_destroy / fm_problem_destroy (NULL is a no-op).
 * - Thread safety: different handles may be used concurrently from different
 *   threads. One handle must not be used from two threads at the same time
 *   (read-only queries included, unless no thread modifies it). Library calls
 *   use worker threads internally (see fm_solver_options.threads).
 * - Arrays are flat, row-major: positions are #V*3 values (x0 y0 z0 x1 ...),
 *   UVs #*2. Output arrays are caller-provided; every function that writes an
 *   array takes the number of elements (vertices, faces, corners, ...) the
 *   buffer holds and fails with FM_ERROR_INVALID_ARGUMENT if it is too small.
 *   Query the sizes first (fm_mesh_get_info).
 * - Enumerations end with a *_MAX_ENUM = 0x7fffffff member so they are 32-bit
 *   in C and C++ alike; enum-typed struct fields are int32_t.
 * - Versioned structs: every options, report and target struct starts with a
 *   `size` member, set to sizeof(struct) at the caller's compile time by its
 *   fm_*_default() initialiser (static inline functions in this header). The
 *   library reads/writes only the first `size` bytes, so a program compiled
 *   against an older header keeps working when fields are appended; a newer
 *   program running on an older library is accepted as long as the fields the
 *   library does not know are left at zero. Always call the initialiser first.
 * - Progress: long-running functions take an fm_progress_fn and a user
 *   pointer (both may be NULL). The callback receives a phase name and a
 *   fraction in [0, 1]; returning non-zero cancels the operation, which then
 *   returns FM_ERROR_CANCELLED and leaves its handle unchanged. The callback
 *   may be called from a worker thread, never concurrently for one call.
 */
#ifndef FAIRMESH_FAIRMESH_H
#define FAIRMESH_FAIRMESH_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32) || defined(__CYGWIN__)
#if defined(FM_BUILDING_C_API)
#define FM_API __declspec(dllexport)
#else
#define FM_API __declspec(dllimport)
#endif
#elif defined(__GNUC__) || defined(__clang__)
#define FM_API __attribute__((visibility("default")))
#else
#define FM_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------------ version */

/** Version of the ABI described by this header. Incremented on incompatible
 *  changes only (appending struct fields or functions is compatible). */
#define FM_ABI_VERSION 1

/** The library's version string ("0.1.0"); major/minor/patch may be NULL. */
FM_API const char* fm_version(int* major, int* minor, int* patch);
/** The ABI version the library was built with (compare with FM_ABI_VERSION). */
FM_API int fm_abi_version(void);
/** "optimizer" followed by the registered stages (fm_stage_count), comma
 *  separated ("optimizer,denoise,..."); valid while the library is loaded. */
FM_API const char* fm_capabilities(void);

/* ------------------------------------------------------------------- errors */

typedef enum fm_status {
  FM_OK = 0,
  /** A NULL handle or pointer, a wrong size, an out-of-range index or option. */
  FM_ERROR_INVALID_ARGUMENT = 1,
  /** The input data is unusable (NaN/Inf positions, degenerate topology, ...). */
  FM_ERROR_INPUT = 2,
  /** Processing failed (singular system, unconstrained component, solver failure). */
  FM_ERROR_PROCESSING = 3,
  /** An output could not be produced or written. */
  FM_ERROR_OUTPUT = 4,
  /** The progress callback asked to stop. */
  FM_ERROR_CANCELLED = 5,
  FM_ERROR_OUT_OF_MEMORY = 6,
  /** The operation is not available in this build (see fm_capabilities). */
  FM_ERROR_UNSUPPORTED = 7,
  /** A bug in fairmesh (an unexpected exception); please report the message. */
  FM_ERROR_INTERNAL = 8,
  FM_STATUS_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_status;

/** The calling thread's message for its last failed call ("" after success).
 *  Valid until the thread's next fallible fm_ call. */
FM_API const char* fm_last_error_message(void);
/** A constant name for a status ("FM_ERROR_INPUT"). */
FM_API const char* fm_status_string(fm_status status);

/** Progress callback: return 0 to continue, non-zero to cancel. */
typedef int (*fm_progress_fn)(const char* phase, double fraction, void* user_data);

/* --------------------------------------------------------------------- mesh */

/** A polygon mesh: positions (double precision), faces of 3 or more corners,
 *  optional UV layers, optional normals, optional shapes (morph targets /
 *  shape keys as absolute positions), optional vertex locks. Stages process it
 *  in place. */
typedef struct fm_mesh fm_mesh;

/** Where per-element data lives. */
typedef enum fm_domain {
  FM_DOMAIN_VERTEX = 0, /**< one value per vertex */
  FM_DOMAIN_CORNER = 1 /**< one value per face corner (Blender "loops"), in face order */,
  FM_DOMAIN_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_domain;

/** Creates a mesh from #V*3 positions and polygon faces: face_sizes[f] corners
 *  each (>= 3), their vertex indices concatenated in `indices` (index_count =
 *  sum of face_sizes). face_sizes may be NULL for a triangle mesh (then
 *  index_count = 3 * face_count). Faces are counter-clockwise seen from
 *  outside. Fails with FM_ERROR_INVALID_ARGUMENT for NULL pointers or
 *  inconsistent counts and out-of-range or repeated corner indices, and with
 *  FM_ERROR_INPUT for NaN/Inf positions. */
FM_API fm_status fm_mesh_create(const double* positions, size_t vertex_count,
                                const uint32_t* face_sizes, size_t face_count,
                                const uint32_t* indices, size_t index_count, fm_mesh** out);
/** The same with single-precision positions. */
FM_API fm_status fm_mesh_create_f(const float* positions, size_t vertex_count,
                                  const uint32_t* face_sizes, size_t face_count,
                                  const uint32_t* indices, size_t index_count, fm_mesh** out);
/** An independent copy. */
FM_API fm_status fm_mesh_clone(const fm_mesh* mesh, fm_mesh** out);
FM_API void fm_mesh_destroy(fm_mesh* mesh);

typedef struct fm_mesh_info {
  size_t size;
  size_t vertex_count;
  size_t face_count;
  size_t index_count; /**< face corners (sum of face sizes) */
  size_t uv_layer_count;
  size_t shape_count;
  int32_t triangulated;     /**< every face has 3 corners */
  int32_t has_normals;      /**< normals were given (fm_mesh_set_normals) */
  int32_t normal_domain;    /**< fm_domain of the given normals */
  int32_t has_vertex_locks; /**< fm_mesh_set_vertex_locks was given a mask */
  /** Number of connectivity-changing operations applied since creation
   *  (stages that make new faces); see fm_mesh_get_vertex_origin. */
  int32_t connectivity_changes;
} fm_mesh_info;
FM_API fm_status fm_mesh_info_init(fm_mesh_info* info, size_t struct_size);
static inline void fm_mesh_info_default(fm_mesh_info* info) {
  fm_mesh_info_init(info, sizeof *info);
}
FM_API fm_status fm_mesh_get_info(const fm_mesh* mesh, fm_mesh_info* info);

/** Replaces all positions (vertex_count must match the mesh). */
FM_API fm_status fm_mesh_set_positions(fm_mesh* mesh, const double* positions, size_t vertex_count);
FM_API fm_status fm_mesh_set_positions_f(fm_mesh* mesh, const float* positions,
                                         size_t vertex_count);
/** Copies the positions into `out` (room for `vertex_capacity` vertices). */
FM_API fm_status fm_mesh_get_positions(const fm_mesh* mesh, double* out, size_t vertex_capacity);
FM_API fm_status fm_mesh_get_positions_f(const fm_mesh* mesh, float* out, size_t vertex_capacity);
/** Copies the faces: face sizes (room for `face_capacity`; may be NULL) and the
 *  concatenated corner indices (room for `index_capacity`; may be NULL). */
FM_API fm_status fm_mesh_get_faces(const fm_mesh* mesh, uint32_t* face_sizes, size_t face_capacity,
                                   uint32_t* indices, size_t index_capacity);

/** Adds a UV layer (count*2 values; count = #V for FM_DOMAIN_VERTEX, #corners
 *  for FM_DOMAIN_CORNER). `index` (may be NULL) receives the layer number.
 *  Stages that keep connectivity leave UVs unchanged unless documented
 *  otherwise; simplify keeps each surviving corner's UV and treats UV seams as
 *  curves it never collapses across; subdivide refines UVs face-varying. */
FM_API fm_status fm_mesh_add_uvs(fm_mesh* mesh, const double* uvs, size_t count, fm_domain domain,
                                 size_t* index);
FM_API fm_status fm_mesh_add_uvs_f(fm_mesh* mesh, const float* uvs, size_t count, fm_domain domain,
                                   size_t* index);
/** Copies UV layer `layer` (in its own domain; `capacity` elements of 2 values). */
FM_API fm_status fm_mesh_get_uvs(const fm_mesh* mesh, size_t layer, double* out, size_t capacity);
FM_API fm_status fm_mesh_get_uvs_f(const fm_mesh* mesh, size_t layer, float* out, size_t capacity);
/** Domain of UV layer `layer`. */
FM_API fm_status fm_mesh_get_uv_domain(const fm_mesh* mesh, size_t layer, fm_domain* domain);

/** Gives input normals (count*3 values, per vertex or per corner). Only their
 *  grouping matters: fm_mesh_compute_normals keeps corners whose input normals
 *  differ apart (hard edges). NULL removes them. */
FM_API fm_status fm_mesh_set_normals(fm_mesh* mesh, const double* normals, size_t count,
                                     fm_domain domain);
/** Area-weighted unit normals of the current positions, per vertex or per
 *  corner (`capacity` elements of 3 values). Per corner, the corners of a
 *  vertex are averaged together unless the input normals (fm_mesh_set_normals,
 *  per corner) separated them. Degenerate neighbourhoods give (0, 0, 0). */
FM_API fm_status fm_mesh_compute_normals(const fm_mesh* mesh, fm_domain domain, double* out,
                                         size_t capacity);

/** Adds a shape (morph target / shape key) as #V*3 absolute positions of the
 *  same vertices. fm_run_stage passes shapes to the stage as morph targets
 *  (displacements from the base): a stage that processes morph targets
 *  updates them, otherwise a shape keeps its displacement from the moved
 *  base. `index` (may be NULL) receives its number. */
FM_API fm_status fm_mesh_add_shape(fm_mesh* mesh, const double* positions, size_t vertex_count,
                                   size_t* index);
FM_API fm_status fm_mesh_add_shape_f(fm_mesh* mesh, const float* positions, size_t vertex_count,
                                     size_t* index);
FM_API fm_status fm_mesh_get_shape(const fm_mesh* mesh, size_t shape, double* out,
                                   size_t vertex_capacity);
FM_API fm_status fm_mesh_get_shape_f(const fm_mesh* mesh, size_t shape, float* out,
                                     size_t vertex_capacity);

/** Vertex locks: locked[v] != 0 means vertex v must not move: fm_run_stage
 *  restores locked vertices exactly after the stage (and keeps the locks on
 *  vertices traced through connectivity changes). A DCC's "only selected"
 *  mode locks the unselected vertices. NULL removes the mask. */
FM_API fm_status fm_mesh_set_vertex_locks(fm_mesh* mesh, const uint8_t* locked,
                                          size_t vertex_count);

/** Face groups (#F values, e.g. material indices; NULL removes them).
 *  fm_run_stage hands each group to the stage as its own primitive, so group
 *  borders are material borders for the stage; connectivity changes carry
 *  each face's group. */
FM_API fm_status fm_mesh_set_face_groups(fm_mesh* mesh, const int32_t* groups, size_t face_count);
/** Copies the face groups (room for `capacity` faces; 0 for every face when
 *  none were set). */
FM_API fm_status fm_mesh_get_face_groups(const fm_mesh* mesh, int32_t* out, size_t capacity);

/** Origins after connectivity changes, relative to the mesh as created:
 *  vertex_origin[v] is the created vertex that vertex v is, or -1;
 *  face_origin[f] the created face that face f lies in or descends from, or
 *  -1; corner_origin[c] the created corner whose per-corner data corner c
 *  carries, or -1. Before any connectivity change all three are the identity.
 *  fm_run_stage traces a new vertex to an old one at the bit-identical
 *  position (e.g. simplify's survivors) and sets every other entry to -1. */
FM_API fm_status fm_mesh_get_vertex_origin(const fm_mesh* mesh, int32_t* out, size_t capacity);
FM_API fm_status fm_mesh_get_face_origin(const fm_mesh* mesh, int32_t* out, size_t capacity);
FM_API fm_status fm_mesh_get_corner_origin(const fm_mesh* mesh, int32_t* out, size_t capacity);
/** Maps per-vertex data of the mesh as created (source_count = created vertex
 *  count, `components` values per vertex, e.g. vertex-group weights or
 *  colours) to the current vertices through the linear map of the
 *  connectivity changes: traced vertices keep their value, untraced ones
 *  (origin -1) get 0. */
FM_API fm_status fm_mesh_transfer_vertex_data(const fm_mesh* mesh, const double* source,
                                              size_t source_count, size_t components, double* out,
                                              size_t capacity);
FM_API fm_status fm_mesh_transfer_vertex_data_f(const fm_mesh* mesh, const float* source,
                                                size_t source_count, size_t components, float* out,
                                                size_t capacity);

/* ---------------------------------------------------------------- optimizer */
/* The global least-squares problem of fairmesh (see constraints.hpp):
 *
 *   E(X) = sum_i w_i^2 |L_i X - delta_i|^2 + sum_c mu_c^2 |x_c - t_c|^2
 *        + face barycenter, edge midpoint, one-ring and linear rows,
 *   subject to x_p = t_p for pinned vertices p,
 *
 * factored once and solved for any number of target sets. Interactive use:
 * pin the handle vertices once, fm_problem_precompute, then call
 * fm_problem_solve with new pin_targets on every mouse move: only the
 * right-hand side changes, nothing is refactored. Adding constraints or pins,
 * setting the Laplacian or the solver options invalidates the factorization
 * (the next precompute/solve redoes it); fm_problem_set_weights keeps the
 * symbolic analysis and refactors numerically. */

typedef struct fm_problem fm_problem;

typedef enum fm_laplacian_weights {
  FM_LAPLACIAN_UNIFORM = 0,          /**< umbrella 1/d: regularises triangles, robust */
  FM_LAPLACIAN_COTANGENT = 1,        /**< cot a + cot b, clamped: follows geometry */
  FM_LAPLACIAN_INVERSE_DISTANCE = 2, /**< 1/|e| */
  FM_LAPLACIAN_MEAN_VALUE = 3 /**< Floater's mean-value weights */,
  FM_LAPLACIAN_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_laplacian_weights;

typedef enum fm_boundary_rows {
  FM_BOUNDARY_ROWS_ONE_RING = 0, /**< boundary rows use the full one-ring */
  FM_BOUNDARY_ROWS_CURVE = 1 /**< boundary rows use the two boundary neighbours */,
  FM_BOUNDARY_ROWS_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_boundary_rows;

typedef struct fm_laplacian_options {
  size_t size;
  int32_t weights;        /**< fm_laplacian_weights (default uniform) */
  int32_t boundary;       /**< fm_boundary_rows (default one-ring) */
  double cotangent_clamp; /**< |cot| limit (default 1e3) */
  int32_t clamp_negative; /**< cotangent: negative edge weights set to 0 (default 1) */
} fm_laplacian_options;
FM_API fm_status fm_laplacian_options_init(fm_laplacian_options* options, size_t struct_size);
static inline void fm_laplacian_options_default(fm_laplacian_options* options) {
  fm_laplacian_options_init(options, sizeof *options);
}

typedef enum fm_solver_backend {
  FM_SOLVER_AUTOMATIC = 0,  /**< direct up to auto_direct_limit, CG beyond */
  FM_SOLVER_CHOLMOD = 1,    /**< sparse Cholesky (CHOLMOD, METIS ordering) */
  FM_SOLVER_EIGEN_LDLT = 2, /**< Eigen simplicial LDL^T (no BLAS) */
  FM_SOLVER_CONJUGATE_GRADIENT = 3 /**< Jacobi-preconditioned CG */,
  FM_SOLVER_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_solver_backend;

typedef enum fm_ordering {
  FM_ORDERING_METIS = 0,
  FM_ORDERING_AMD = 1,
  FM_ORDERING_AUTOMATIC = 2,
  FM_ORDERING_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_ordering;

typedef struct fm_solver_options {
  size_t size;
  int32_t backend;           /**< fm_solver_backend (default automatic) */
  int32_t ordering;          /**< fm_ordering (default METIS) */
  int32_t threads;           /**< worker threads, 0 = all cores (results identical) */
  int32_t auto_direct_limit; /**< automatic: largest direct system (unknowns, 200000) */
  double cg_tolerance;       /**< CG relative residual (1e-10) */
  int32_t cg_max_iterations; /**< CG iteration limit (20000) */
  int32_t compute_energies;  /**< fill fm_solve_report energies (default 1) */
} fm_solver_options;
FM_API fm_status fm_solver_options_init(fm_solver_options* options, size_t struct_size);
static inline void fm_solver_options_default(fm_solver_options* options) {
  fm_solver_options_init(options, sizeof *options);
}

/** What to do with connected components that carry no constraint. */
typedef enum fm_free_components {
  FM_FREE_COMPONENTS_ERROR = 0, /**< fail with FM_ERROR_PROCESSING naming the component */
  FM_FREE_COMPONENTS_ANCHOR = 1 /**< add weak vertex rows to the reference positions */,
  FM_FREE_COMPONENTS_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_free_components;

/** Constraint kinds (for fm_problem_set_weights and the energy arrays). */
typedef enum fm_term {
  FM_TERM_LAPLACIAN = 0,
  FM_TERM_VERTEX = 1,
  FM_TERM_FACE = 2,
  FM_TERM_EDGE = 3,
  FM_TERM_RING = 4,
  FM_TERM_LINEAR = 5,
  FM_TERM_ANCHOR = 6,
  FM_TERM_COUNT = 7,
  FM_TERM_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_term;

/** An empty problem over `vertex_count` unknown vertices. */
FM_API fm_status fm_problem_create(size_t vertex_count, fm_problem** out);
FM_API void fm_problem_destroy(fm_problem* problem);

/** Sets the fairness operator from a mesh with the problem's vertex count
 *  (weights computed from its current positions; polygon faces are
 *  fan-triangulated, except for uniform weights, which use the polygon edges).
 *  `options` may be NULL for the defaults. */
FM_API fm_status fm_problem_set_laplacian(fm_problem* problem, const fm_mesh* mesh,
                                          const fm_laplacian_options* options);
/** Removes the fairness operator (a pure fitting problem). */
FM_API fm_status fm_problem_clear_laplacian(fm_problem* problem);

/* Soft constraints. `weights` gives one weight per element, or is NULL to use
 * `weight` for all. Constraints accumulate in call order, which is the order of
 * their targets (fm_targets). Indices are vertex indices of the problem. */
/** Vertex rows mu * |x_v - t|, t = vertex target (default: the reference). */
FM_API fm_status fm_problem_add_vertex_constraints(fm_problem* problem, const uint32_t* vertices,
                                                   size_t count, const double* weights,
                                                   double weight);
/** Face barycenter rows lambda * (x_a + x_b + x_c), 3 indices per triangle;
 *  target: the same sum over the reference. */
FM_API fm_status fm_problem_add_face_constraints(fm_problem* problem, const uint32_t* triangles,
                                                 size_t count, const double* weights,
                                                 double weight);
/** One barycenter row per triangle of `mesh` (polygons fan-triangulated). */
FM_API fm_status fm_problem_add_mesh_face_constraints(fm_problem* problem, const fm_mesh* mesh,
                                                      double weight);
/** Edge midpoint rows eta * (x_a + x_b)/2, 2 indices per edge. */
FM_API fm_status fm_problem_add_edge_constraints(fm_problem* problem, const uint32_t* edges,
                                                 size_t count, const double* weights,
                                                 double weight);
/** One-ring barycenter rows (needs a Laplacian: it defines the one-rings). */
FM_API fm_status fm_problem_add_ring_constraints(fm_problem* problem, const uint32_t* vertices,
                                                 size_t count, const double* weights,
                                                 double weight);
/** A general row weight * sum_j a_j x_{v_j} with target t (3 values, NULL =
 *  0). relative != 0: target = sum_j a_j r_j + t over the reference r. */
FM_API fm_status fm_problem_add_linear_constraint(fm_problem* problem, const uint32_t* vertices,
                                                  const double* coefficients, size_t term_count,
                                                  double weight, const double* target,
                                                  int relative);
/** Hard pins: x_p equals its pin target exactly (the unknown is eliminated).
 *  Pins accumulate in call order (the order of fm_targets.pin_targets). */
FM_API fm_status fm_problem_add_pins(fm_problem* problem, const uint32_t* vertices, size_t count);
/** Removes all pins / all soft constraints (not the Laplacian). */
FM_API fm_status fm_problem_clear_pins(fm_problem* problem);
FM_API fm_status fm_problem_clear_constraints(fm_problem* problem);
/** Per-row weights of the Laplacian (#V values; 0 drops a row); NULL resets to 1. */
FM_API fm_status fm_problem_set_laplacian_weights(fm_problem* problem, const double* weights,
                                                  size_t count);
/** Replaces the weights of every constraint of one kind (FM_TERM_VERTEX,
 *  FACE, EDGE, RING, LINEAR; `count` = number of such constraints) or the
 *  Laplacian row weights (FM_TERM_LAPLACIAN). The structure is unchanged, so
 *  the next precompute reuses the symbolic analysis (numeric refactor only). */
FM_API fm_status fm_problem_set_weights(fm_problem* problem, fm_term term, const double* weights,
                                        size_t count);
FM_API fm_status fm_problem_set_free_components(fm_problem* problem, fm_free_components mode,
                                                double anchor_weight);
/** Solver settings (NULL: defaults). Invalidates the factorization. */
FM_API fm_status fm_problem_set_solver_options(fm_problem* problem,
                                               const fm_solver_options* options);

typedef struct fm_precompute_report {
  size_t size;
  int32_t backend;             /**< fm_solver_backend actually used */
  int32_t supernodal;          /**< CHOLMOD chose the supernodal method */
  int32_t unknowns;            /**< free vertices (#V minus pins) */
  int32_t components;          /**< connected components of the unknowns */
  int32_t anchored_components; /**< components given anchors (FM_FREE_COMPONENTS_ANCHOR) */
  int32_t factorizations;      /**< full (symbolic + numeric) factorizations so far */
  int32_t refactorizations;    /**< numeric-only refactorizations so far (set_weights) */
  size_t rows;                 /**< rows of A per coordinate */
  size_t nnz_a, nnz_system, nnz_factor;
  size_t peak_memory_bytes; /**< estimate: system + factor */
  double factor_flops;
  double assembly_seconds, analysis_seconds, factorization_seconds;
} fm_precompute_report;
FM_API fm_status fm_precompute_report_init(fm_precompute_report* report, size_t struct_size);
static inline void fm_precompute_report_default(fm_precompute_report* report) {
  fm_precompute_report_init(report, sizeof *report);
}

/** Assembly, ordering and factorization (done by the first solve otherwise).
 *  Does nothing if the factorization is current. `report` may be NULL. */
FM_API fm_status fm_problem_precompute(fm_problem* problem, fm_progress_fn progress,
                                       void* user_data, fm_precompute_report* report);
/** The report of the current factorization (zeros before the first one). */
FM_API fm_status fm_problem_get_precompute_report(const fm_problem* problem,
                                                  fm_precompute_report* report);

/** Right-hand side data of one solve. Only `reference` is required; a NULL
 *  member is derived from it (vertex and pin targets: reference positions;
 *  Laplacian targets: 0; linear rows: their own targets). */
typedef struct fm_targets {
  size_t size;
  const double* reference;         /**< #V*3 reference positions (required) */
  size_t vertex_count;             /**< #V of `reference` (must equal the problem's) */
  const double* vertex_targets;    /**< #vertex constraints * 3, or NULL */
  const double* pin_targets;       /**< #pins * 3, or NULL */
  const double* laplacian_targets; /**< #V * 3 (delta), or NULL */
  const double* linear_targets;    /**< #linear constraints * 3, or NULL */
} fm_targets;
FM_API fm_status fm_targets_init(fm_targets* targets, size_t struct_size);
static inline void fm_targets_default(fm_targets* targets) {
  fm_targets_init(targets, sizeof *targets);
}

typedef struct fm_solve_report {
  size_t size;
  double residual;                     /**< |A^T A X - A^T b| / |A^T b| */
  int32_t iterations;                  /**< CG iterations (0 for direct) */
  int32_t converged;                   /**< 0 if CG stopped at its limit */
  double energy_before[FM_TERM_COUNT]; /**< per fm_term, at the reference */
  double energy_after[FM_TERM_COUNT];  /**< per fm_term, at the solution */
  double rhs_seconds, solve_seconds;
} fm_solve_report;
FM_API fm_status fm_solve_report_init(fm_solve_report* report, size_t struct_size);
static inline void fm_solve_report_default(fm_solve_report* report) {
  fm_solve_report_init(report, sizeof *report);
}

/** Solves for one target set, writing #V*3 positions into `out` (room for
 *  `vertex_capacity` vertices). Precomputes first if needed. */
FM_API fm_status fm_problem_solve(fm_problem* problem, const fm_targets* targets, double* out,
                                  size_t vertex_capacity, fm_progress_fn progress, void* user_data,
                                  fm_solve_report* report);
/** Solves `count` target sets with one factorization and batched right-hand
 *  sides; solution k is written at out + k * vertex_capacity * 3. `reports`
 *  (may be NULL) is an array of `count` reports, each initialised. */
FM_API fm_status fm_problem_solve_batch(fm_problem* problem, const fm_targets* targets,
                                        size_t count, double* out, size_t vertex_capacity,
                                        fm_progress_fn progress, void* user_data,
                                        fm_solve_report* reports);

/* ------------------------------------------------------------------- stages */
/* Stages (denoise, simplify, improve, subdivide, ... whatever this build's
 * pipeline registry holds, plus stages a host registers itself) run on an
 * fm_mesh through one generic entry point, fm_run_stage, with the same option
 * names, defaults, ranges and messages as `fairmesh run --stage NAME:opt=v`
 * and pipeline files. fm_stage_count/fm_stage_name/fm_stage_option list what
 * is there, so a host can build its user interface from the registry.
 *
 * Strings returned by these functions (names, help texts, defaults) stay valid
 * until the library is unloaded. */

/** Number of registered stages (built-in ones and fm_register_stage ones). */
FM_API size_t fm_stage_count(void);
/** Name of stage `index` (0 <= index < fm_stage_count()). */
FM_API fm_status fm_stage_name(size_t index, const char** name);

typedef enum fm_option_type {
  FM_OPTION_BOOLEAN = 0, /**< "true"/"false" (also 1/0, yes/no, on/off) */
  FM_OPTION_INTEGER = 1,
  FM_OPTION_NUMBER = 2,
  FM_OPTION_CHOICE = 3, /**< one of `choices` */
  FM_OPTION_TEXT = 4,
  FM_OPTION_TYPE_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_option_type;

/** One option of a stage (read with fm_stage_option; given to fm_register_stage). */
typedef struct fm_option_spec {
  size_t size;
  const char* name;
  int32_t type;              /**< fm_option_type (FM_OPTION_NUMBER) */
  const char* help;          /**< one line, may be NULL when registering */
  const char* default_value; /**< as text: "0.5", "true", "uniform" (required when registering) */
  double min, max;           /**< integer/number: inclusive range (-HUGE_VAL, HUGE_VAL) */
  int32_t min_exclusive;     /**< number: `min` itself is not allowed */
  const char* choices;       /**< FM_OPTION_CHOICE: accepted strings, comma separated */
} fm_option_spec;
FM_API fm_status fm_option_spec_init(fm_option_spec* spec, size_t struct_size);
static inline void fm_option_spec_default(fm_option_spec* spec) {
  fm_option_spec_init(spec, sizeof *spec);
}

typedef struct fm_stage_info {
  size_t size;
  const char* name;
  const char* summary;          /**< one line */
  size_t option_count;          /**< options, read them with fm_stage_option */
  int32_t changes_connectivity; /**< the stage makes new vertices/faces (simplify, subdivide) */
} fm_stage_info;
FM_API fm_status fm_stage_info_init(fm_stage_info* info, size_t struct_size);
static inline void fm_stage_info_default(fm_stage_info* info) {
  fm_stage_info_init(info, sizeof *info);
}
/** Describes stage `stage`; FM_ERROR_UNSUPPORTED for a name this build lacks. */
FM_API fm_status fm_stage_get_info(const char* stage, fm_stage_info* info);
/** Option `index` of stage `stage` (0 <= index < info.option_count). */
FM_API fm_status fm_stage_option(const char* stage, size_t index, fm_option_spec* spec);

/** Runs stage `stage` on the mesh in place. `options` is "name=value,..."
 *  (NULL or "" for the defaults), checked like the CLI's
 *  `--stage NAME:name=value,...`: an unknown option, a wrong type or an
 *  out-of-range value fails with FM_ERROR_INVALID_ARGUMENT and a message
 *  listing what is accepted; an unknown stage fails with
 *  FM_ERROR_UNSUPPORTED and a message listing the stages of this build.
 *  Stage errors map to FM_ERROR_INPUT / FM_ERROR_PROCESSING / ... with the
 *  stage's message. On failure or cancellation the mesh is unchanged.
 *
 *  What is kept: UV layers (per vertex and per corner) and shapes are passed
 *  to the stage as glTF-like attribute streams and morph targets and read
 *  back; face groups become separate primitives (material borders). When the
 *  stage keeps connectivity, positions, shapes and UVs are read back per
 *  vertex/corner and locked vertices (fm_mesh_set_vertex_locks) are restored
 *  exactly afterwards: a stage does not see the locks, so their neighbours
 *  may move as if they were free. When the stage changes connectivity the
 *  mesh is rebuilt from its output (coincident vertices merged); a new vertex
 *  at the bit-identical position of an old one keeps its origin
 *  (fm_mesh_get_vertex_origin), its lock and its shape offsets, other vertices
 *  get origin -1; face and corner origins are -1, face groups come from the
 *  primitives, per-vertex normals given with fm_mesh_set_normals are dropped.
 *  The stage's report is kept in the mesh (fm_mesh_get_stage_report). */
FM_API fm_status fm_run_stage(fm_mesh* mesh, const char* stage, const char* options,
                              fm_progress_fn progress, void* user_data);

/** Runs a pipeline over the mesh: `pipeline_json` is the text of a pipeline
 *  file as `fairmesh run PIPELINE.json IN OUT` reads it (docs/pipelines.md):
 *  {"stages": [{"stage": NAME, OPTION: VALUE, ...}, ...]}, built-in and
 *  registered host stages alike. The stages run in order on one copy of the
 *  mesh and are committed together: on failure or cancellation the mesh is
 *  unchanged. As in the CLI, stages that use a reference surface (improve,
 *  fit without a target file) get the mesh before the last
 *  connectivity-changing stage; before any, `reference` (may be NULL), e.g.
 *  the original of an external simplifier (improve alone then projects onto
 *  it and bounds the error against it, as fm_improve with it). A malformed
 *  pipeline (invalid JSON, an unknown key, stage or option, a value out of
 *  range, a stage that needs a reference it cannot get) fails with
 *  FM_ERROR_INVALID_ARGUMENT and the parser's message, before any work;
 *  stage errors map as in fm_run_stage. The report
 *  (fm_mesh_get_stage_report) is one report of the whole pipeline: every
 *  stage's metrics, notes and warnings, and "stages": [each stage's report]
 *  (a one-stage pipeline: that stage's report, as fm_run_stage). */
FM_API fm_status fm_run_pipeline(fm_mesh* mesh, const char* pipeline_json, const fm_mesh* reference,
                                 fm_progress_fn progress, void* user_data);

/** Checks a pipeline without running it, as `fairmesh run --dry-run` does:
 *  the JSON, every stage and option, and that every stage that needs a
 *  reference surface gets one (`with_reference` nonzero: as if
 *  fm_run_pipeline were given a reference mesh). Stages that read files when
 *  created (fit's target) read them. FM_OK or the error fm_run_pipeline would
 *  fail with before any work. */
FM_API fm_status fm_check_pipeline(const char* pipeline_json, int32_t with_reference);

/** The report of the last successful fm_run_stage on this mesh as JSON:
 *  {"stage": NAME, "seconds": S, "metrics": {NAME: NUMBER, ...}, "notes":
 *  {NAME: TEXT, ...}, "warnings": [TEXT, ...]} ("" before the first run).
 *  Writes at most `capacity` bytes including the terminating NUL into `out`
 *  (may be NULL with capacity 0); `length` (may be NULL) receives the full
 *  length without the NUL, so a host can size its buffer first. Fails with
 *  FM_ERROR_INVALID_ARGUMENT when the buffer is too small (nothing written). */
FM_API fm_status fm_mesh_get_stage_report(const fm_mesh* mesh, char* out, size_t capacity,
                                          size_t* length);
/** One metric of that report; FM_ERROR_INVALID_ARGUMENT when it has none of that name. */
FM_API fm_status fm_mesh_get_stage_metric(const fm_mesh* mesh, const char* name, double* value);

/* ---- host stages: a host registers its own stage (e.g. a DCC-specific
 * operation), which then runs through fm_run_stage like a built-in one and
 * is listed by fm_stage_count / fm_stage_name. */

/** Options and reporting of one run of a host stage (valid during the call). */
typedef struct fm_stage_args fm_stage_args;
/** A host stage: processes `mesh` in place (it may replace connectivity with
 *  fm_mesh_set_faces). Return FM_OK, or an error status after
 *  fm_stage_set_error. Called from the thread that called fm_run_stage or a
 *  worker thread; must be callable concurrently on different meshes. */
typedef fm_status (*fm_stage_fn)(fm_mesh* mesh, const fm_stage_args* args, void* user_data);

typedef struct fm_stage_definition {
  size_t size;
  const char* name;    /**< [a-z0-9_]+, not taken yet */
  const char* summary; /**< one line (may be NULL) */
  const fm_option_spec* options;
  size_t option_count;
  int32_t changes_connectivity; /**< the stage may replace the faces */
  fm_stage_fn run;
  void* user_data; /**< passed to `run` */
} fm_stage_definition;
FM_API fm_status fm_stage_definition_init(fm_stage_definition* definition, size_t struct_size);
static inline void fm_stage_definition_default(fm_stage_definition* definition) {
  fm_stage_definition_init(definition, sizeof *definition);
}
/** Registers a host stage (strings are copied). FM_ERROR_INVALID_ARGUMENT for
 *  a taken or malformed name, an unknown option type or a default value that
 *  does not satisfy its own spec. Registered stages stay for the lifetime of
 *  the library. Thread safe. */
FM_API fm_status fm_register_stage(const fm_stage_definition* definition);

/** Validated option values of the current run (defaults filled in). Integers
 *  are accepted for number options; a mistyped or unknown name fails with
 *  FM_ERROR_INVALID_ARGUMENT. Strings stay valid during the call. */
FM_API fm_status fm_stage_get_bool(const fm_stage_args* args, const char* name, int32_t* value);
FM_API fm_status fm_stage_get_integer(const fm_stage_args* args, const char* name, int64_t* value);
FM_API fm_status fm_stage_get_number(const fm_stage_args* args, const char* name, double* value);
FM_API fm_status fm_stage_get_string(const fm_stage_args* args, const char* name,
                                     const char** value);
/** Reports progress; returns FM_ERROR_CANCELLED when the run was cancelled
 *  (the stage should then return that status). */
FM_API fm_status fm_stage_report_progress(const fm_stage_args* args, const char* phase,
                                          double fraction);
/** Adds a metric to the run's report. */
FM_API fm_status fm_stage_add_metric(const fm_stage_args* args, const char* name, double value);
/** Sets the message of the error the stage is about to return. */
FM_API fm_status fm_stage_set_error(const fm_stage_args* args, const char* message);

/** Replaces the mesh's positions and faces (#V*3 positions; faces as in
 *  fm_mesh_create), checked like fm_mesh_create. Per-vertex data (vertex UV
 *  layers, shapes, locks) is kept when the vertex count is unchanged,
 *  per-corner data when the face sizes are unchanged, face groups when the
 *  face count is; otherwise it is dropped (all UV layers, if any layer
 *  cannot be kept). Meant for host stages that change connectivity. */
FM_API fm_status fm_mesh_set_faces(fm_mesh* mesh, const double* positions, size_t vertex_count,
                                   const uint32_t* face_sizes, size_t face_count,
                                   const uint32_t* indices, size_t index_count);

/* ------------------------------------------------------- typed stage calls */
/* fm_denoise, fm_simplify, fm_improve, fm_simplify_improve, fm_subdivide and
 * fm_fit run the built-in stages of the same names with typed option structs
 * instead of fm_run_stage's "name=value" text. They are the same stages
 * (same code path, results identical to fm_run_stage with the same values):
 * same defaults, ranges and messages, the same handling of UVs, shapes, face
 * groups and vertex locks, the stage report in fm_mesh_get_stage_report.
 * Each returns FM_ERROR_UNSUPPORTED when this build lacks the stage.
 *
 * Options structs follow the versioning rule of this header, per member:
 * - initialise with fm_<stage>_options_default (or _init with your sizeof),
 *   which fills the defaults of the stage's registered options (the values
 *   `fairmesh stages` lists), then change members;
 * - the library reads only the members lying entirely within the first
 *   `size` bytes; the others take their defaults. A program compiled against
 *   an older, smaller struct keeps working when members are appended;
 * - `size` 0 (an uninitialised struct) or smaller than the `size` member
 *   fails with FM_ERROR_INVALID_ARGUMENT; a `size` beyond this library's
 *   struct is accepted only when the unknown bytes are zero (a newer program
 *   that left the newer members at the defaults of this library's init),
 *   else FM_ERROR_INVALID_ARGUMENT;
 * - enumerations are int32_t members holding the constants below; booleans
 *   are int32_t (0 = false, any other value = true). Out-of-range numbers and
 *   unknown enumeration values fail with FM_ERROR_INVALID_ARGUMENT naming the
 *   member; the mesh is then unchanged.
 * A NULL options pointer means all defaults. */

/** Denoise: feature detection. */
typedef enum fm_denoise_features {
  FM_DENOISE_FEATURES_AUTO = 0, /**< detect creases and corners */
  FM_DENOISE_FEATURES_OFF = 1,
  FM_DENOISE_FEATURES_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_denoise_features;

/** Denoise: the second, normal-guided pass. */
typedef enum fm_denoise_normal_guided {
  FM_DENOISE_NORMAL_GUIDED_AUTO = 0, /**< when creases were found */
  FM_DENOISE_NORMAL_GUIDED_ON = 1,
  FM_DENOISE_NORMAL_GUIDED_OFF = 2,
  FM_DENOISE_NORMAL_GUIDED_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_denoise_normal_guided;

/** Denoise: boundary vertices. */
typedef enum fm_denoise_boundary {
  FM_DENOISE_BOUNDARY_FIXED = 0,            /**< pinned */
  FM_DENOISE_BOUNDARY_FREE = 1,             /**< like interior vertices */
  FM_DENOISE_BOUNDARY_SMOOTH = 2,           /**< smoothed as curves */
  FM_DENOISE_BOUNDARY_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_denoise_boundary;

/** Options of fm_denoise (the "denoise" stage; defaults in brackets). */
typedef struct fm_denoise_options {
  size_t size;
  double strength;       /**< 0 barely smooths, 1 smooths strongly [0.7], in [0, 1] */
  double lambda;         /**< face barycenter weight, smaller = smoother; 0 = from strength [0] */
  double mu;             /**< positional weight of crease vertices [1] */
  double crease_weight;  /**< edge-midpoint weight along crease edges [1] */
  int32_t features;      /**< fm_denoise_features [AUTO] */
  double feature_angle;  /**< crease dihedral angle, degrees, in (0, 180] [35] */
  int32_t normal_guided; /**< fm_denoise_normal_guided [AUTO] */
  int32_t normal_guided_iterations; /**< re-solves of the normal-guided pass [10] */
  int32_t boundary;                 /**< fm_denoise_boundary [FIXED] */
  int32_t weights;                  /**< fm_laplacian_weights [UNIFORM] */
  int32_t preserve_volume;          /**< closed meshes: restore the volume [1] */
  int32_t pin_corners;              /**< pin detected corners [1] */
  int32_t adaptive_lambda;          /**< meshes without creases, lambda not given: lambda from
                                         the noise level estimated from the mesh [1] */
  /* appended later: older callers pass a smaller struct_size */
  double noise_budget;         /**< no vertex moves further than this many times the estimated
                                    noise (clean input: unchanged); 0 = no budget [3] */
  int32_t fold_guard;          /**< no triangle turns over against the input [1] */
  int32_t normal_displacement; /**< vertices move along their normal only (creases: across
                                    the crease) [1] */
  double tangential_limit;     /**< normal_displacement: tangential motion kept, in estimated
                                    noise levels [0] */
  double max_move;             /**< no vertex moves further than this share of the mesh's
                                    bounding-box diagonal; 0 = none [0] */
} fm_denoise_options;
FM_API fm_status fm_denoise_options_init(fm_denoise_options* options, size_t struct_size);
static inline void fm_denoise_options_default(fm_denoise_options* options) {
  fm_denoise_options_init(options, sizeof *options);
}
/** Feature-preserving, non-shrinking smoothing in place (connectivity kept). */
FM_API fm_status fm_denoise(fm_mesh* mesh, const fm_denoise_options* options,
                            fm_progress_fn progress, void* user_data);

/** Simplify and improve: what happens to NORMAL streams. */
typedef enum fm_normal_handling {
  FM_NORMALS_AUTO = 0,             /**< RECOMPUTE (flat) for flat-shaded input, else KEEP */
  FM_NORMALS_KEEP = 1,             /**< normal discontinuities are seams */
  FM_NORMALS_RECOMPUTE = 2,        /**< rebuilt from the new faces; TANGENT dropped */
  FM_NORMALS_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_normal_handling;

/** Options of fm_simplify (the "simplify" stage). Give one target: ratio, or
 *  faces > 0, or max_error > 0 (ratio then stays at its default). */
typedef struct fm_simplify_options {
  size_t size;
  double ratio;                /**< share of the faces to keep, in (0, 1] [0.5] */
  int64_t faces;               /**< target face count instead (0 = unused) [0] */
  double max_error;            /**< collapse while the error, relative to the bounding-box
                                    diagonal, stays below this (0 = unused) [0] */
  int32_t lock_border;         /**< keep boundaries and face-group borders [1] */
  int32_t preserve_seams;      /**< collapse seam vertices only along their seam [1] */
  double max_normal_deviation; /**< largest face-normal change per collapse, degrees [60] */
  double min_angle;            /**< reject collapses making smaller angles, degrees (0 = off) [0] */
  int32_t max_valence;         /**< reject collapses raising a valence above this (0 = off) [0] */
  double flip_angle;           /**< post-pass: flip edges between faces whose normals differ by at
                                    most this, degrees, when that raises their smallest angle
                                    (0 = off) [0] */
  double flip_tolerance;       /**< post-pass: largest surface change of the flips (chains add
                                    up), relative to the bounding-box diagonal [1e-6] */
  double flip_error_growth;    /**< post-pass: also flip while the faces' estimated distance to
                                    the input stays within this multiple of the decimation's
                                    own error (0 = off) [0] */
  int32_t crease_refine;       /**< split crease edges of thin strips at input crease vertices
                                    and collapse elsewhere back to the target [0] */
  double crease_angle;         /**< crease_refine: dihedral angle above which an input edge is
                                    a crease, degrees, in (0, 180) [45] */
  double crease_aspect;        /**< crease_refine: split crease edges longer than this times
                                    their triangles' height, > 1 [2] */
  int32_t normals;             /**< fm_normal_handling [AUTO] */
  double normal_angle;         /**< normals = RECOMPUTE: hard-edge angle between face normals,
                                    degrees, in [0, 180] (0 = flat) [30] */
  int32_t remesh_iterations;   /**< remesh over the input vertices toward even edges at the same
                                    face count, within the decimation's error: iterations, in
                                    [0, 100] (0 = off) [0] */
  double remesh_error_growth;  /**< remeshing: multiple of the decimation's own estimated error
                                    its faces stay within, > 0 [1] */
  int32_t measure_error;       /**< measure the two-sided Hausdorff distance to the input for the
                                    report (off: -1 there) [1] */
  double max_distance;         /**< ratio and faces targets stop at this measured distance to the
                                    input, relative to the mesh's bounding-box diagonal: more
                                    faces are kept (0 = no cap) [0.01] */
} fm_simplify_options;
FM_API fm_status fm_simplify_options_init(fm_simplify_options* options, size_t struct_size);
static inline void fm_simplify_options_default(fm_simplify_options* options) {
  fm_simplify_options_init(options, sizeof *options);
}
/** Quadric edge-collapse simplification (new connectivity, see fm_run_stage
 *  for what is traced). */
FM_API fm_status fm_simplify(fm_mesh* mesh, const fm_simplify_options* options,
                             fm_progress_fn progress, void* user_data);

/** Improve: Laplacian targets that keep the shape. */
typedef enum fm_improve_shape {
  FM_IMPROVE_SHAPE_UNIFORM_NORMAL = 0,
  FM_IMPROVE_SHAPE_COTANGENT = 1,
  FM_IMPROVE_SHAPE_ZERO = 2,
  FM_IMPROVE_SHAPE_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_improve_shape;

/** Improve: projection onto the reference. */
typedef enum fm_improve_projection {
  FM_IMPROVE_PROJECTION_NONE = 0,
  FM_IMPROVE_PROJECTION_PROJECT = 1,
  FM_IMPROVE_PROJECTION_PROJECT_AND_RESOLVE = 2,
  FM_IMPROVE_PROJECTION_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_improve_projection;

/** Options of fm_improve (the "improve" stage). */
typedef struct fm_improve_options {
  size_t size;
  int32_t shape;         /**< fm_improve_shape [UNIFORM_NORMAL] */
  double fidelity;       /**< weight pulling vertices to their input positions [0.1] */
  double curve_fidelity; /**< the same on creases, seams, borders, > 0 [0.1] */
  double barycenter;     /**< weight of face barycenter rows (0 = none) [0] */
  double density;        /**< input vertex density to keep, in [0, 1] [1] */
  double feature_angle;  /**< crease detection angle, degrees (0 = none) [45] */
  int32_t lock_border;   /**< pin boundaries and face-group borders [1] */
  int32_t slide_curves;  /**< creases, seams, borders slide along themselves [1] */
  int32_t projection;    /**< fm_improve_projection [PROJECT] */
  double
      max_error_growth;  /**< allowed growth of the distance to the reference (0 = no bound) [1] */
  double max_deviation;  /**< no reference: allowed distance to the input, relative [0.001] */
  int32_t repair_rounds; /**< rounds of raising weights at flips and error violations [12] */
  int32_t normals;       /**< fm_normal_handling [AUTO] */
  double normal_angle;   /**< normals = RECOMPUTE: hard-edge angle, degrees, [0, 180] [30] */
  /* appended later: older callers pass a smaller struct_size */
  int32_t polish;      /**< local polish of the worst triangles after the solve [1] */
  double polish_angle; /**< polish triangles with a smallest angle under this, degrees [30] */
  double polish_ratio; /**< polish triangles with a radius ratio under this, [0, 1] [0.9] */
} fm_improve_options;
FM_API fm_status fm_improve_options_init(fm_improve_options* options, size_t struct_size);
static inline void fm_improve_options_default(fm_improve_options* options) {
  fm_improve_options_init(options, sizeof *options);
}
/** Regular triangles by one global solve, connectivity kept. `reference`
 *  (may be NULL) is the surface the error is bounded against and projected
 *  onto, e.g. the mesh before an external simplifier; NULL: the input. */
FM_API fm_status fm_improve(fm_mesh* mesh, const fm_mesh* reference,
                            const fm_improve_options* options, fm_progress_fn progress,
                            void* user_data);
/** fm_simplify then fm_improve against the mesh before simplification (what
 *  the pipeline "simplify, improve" does), committed together: on failure or
 *  cancellation the mesh is unchanged. Either options pointer may be NULL. The
 *  stage report holds both stages' metrics (and "stages": [each report]). */
FM_API fm_status fm_simplify_improve(fm_mesh* mesh, const fm_simplify_options* simplify,
                                     const fm_improve_options* improve, fm_progress_fn progress,
                                     void* user_data);

/** Subdivision schemes (subdivide, fit). */
typedef enum fm_subdivision_scheme {
  FM_SCHEME_AUTO = 0, /**< loop for all-triangle meshes, catmark otherwise */
  FM_SCHEME_LOOP = 1,
  FM_SCHEME_CATMARK = 2,
  FM_SCHEME_BILINEAR = 3,
  FM_SCHEME_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_subdivision_scheme;

/** Boundary interpolation (subdivide, fit). */
typedef enum fm_subdivision_boundary {
  FM_SUBDIVISION_BOUNDARY_NONE = 0,
  FM_SUBDIVISION_BOUNDARY_EDGE_ONLY = 1,
  FM_SUBDIVISION_BOUNDARY_EDGE_AND_CORNER = 2,
  FM_SUBDIVISION_BOUNDARY_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_subdivision_boundary;

/** Subdivide: where the fine positions come from. */
typedef enum fm_subdivide_mode {
  FM_SUBDIVIDE_LIMIT = 0,                 /**< OpenSubdiv's limit surface */
  FM_SUBDIVIDE_REFINED = 1,               /**< the level-K refined points */
  FM_SUBDIVIDE_INTERPOLATE = 2,           /**< global fair solve through the cage vertices */
  FM_SUBDIVIDE_APPROXIMATE = 3,           /**< global fair solve near the cage */
  FM_SUBDIVIDE_MODE_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_subdivide_mode;

/** Subdivide: face-varying (UV) interpolation. */
typedef enum fm_fvar_interpolation {
  FM_FVAR_NONE = 0,
  FM_FVAR_CORNERS_ONLY = 1,
  FM_FVAR_CORNERS_PLUS1 = 2,
  FM_FVAR_CORNERS_PLUS2 = 3,
  FM_FVAR_BOUNDARIES = 4,
  FM_FVAR_ALL = 5,
  FM_FVAR_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_fvar_interpolation;

/** Subdivide: decay of semi-sharp creases. */
typedef enum fm_crease_method {
  FM_CREASE_UNIFORM = 0,
  FM_CREASE_CHAIKIN = 1,
  FM_CREASE_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_crease_method;

/** Subdivide (interpolate): how the cage vertices constrain the solve. */
typedef enum fm_subdivide_pins {
  FM_SUBDIVIDE_PINS_HARD = 0,             /**< exact */
  FM_SUBDIVIDE_PINS_SOFT = 1,             /**< weighted (control_weight) */
  FM_SUBDIVIDE_PINS_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_subdivide_pins;

/** Subdivide (interpolate/approximate): what the surface solve makes fair. */
typedef enum fm_subdivide_fairness {
  FM_SUBDIVIDE_FAIRNESS_DISPLACEMENT = 0,     /**< thin-plate displacement of the limit surface */
  FM_SUBDIVIDE_FAIRNESS_POSITION = 1,         /**< the positions, with `weights` */
  FM_SUBDIVIDE_FAIRNESS_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_subdivide_fairness;

/** Options of fm_subdivide (the "subdivide" stage). */
typedef struct fm_subdivide_options {
  size_t size;
  int32_t levels;           /**< uniform refinement levels, each x4 faces [2] */
  int32_t scheme;           /**< fm_subdivision_scheme [AUTO] */
  int32_t mode;             /**< fm_subdivide_mode [LIMIT] */
  int32_t boundary;         /**< fm_subdivision_boundary [EDGE_AND_CORNER] */
  int32_t fvar;             /**< fm_fvar_interpolation [CORNERS_PLUS1] */
  int32_t crease_method;    /**< fm_crease_method [UNIFORM] */
  int32_t smooth_triangles; /**< catmark: smooth-triangle weights on triangles [0] */
  int32_t weld;             /**< merge bit-identical positions into one cage vertex [1] */
  int64_t max_faces;        /**< refuse refinements beyond this many fine faces [2^26] */
  int32_t weights;          /**< fairness position: fm_laplacian_weights [UNIFORM] */
  int32_t pins;             /**< interpolate: fm_subdivide_pins [HARD] */
  double control_weight;    /**< weight of soft control-vertex rows (pins soft: 0 = 10) [0] */
  double barycenter_weight; /**< approximate: weight of the cage face barycenter rows [1] */
  double reference_weight;  /**< interpolate/approximate: pull to the limit surface [0] */
  int32_t feature_curves;   /**< interpolate/approximate: creases and boundary first [1] */
  int32_t triangulate;      /**< write triangles (0 keeps the fine quads) [1] */
  int32_t fairness;         /**< interpolate/approximate: fm_subdivide_fairness [DISPLACEMENT] */
  double boundary_corner_angle; /**< interpolate/approximate: the boundary curve has a corner
                                     where it turns by more than this, degrees [60] */
  double hard_edge_angle;       /**< edges with split input normals whose faces meet at more
                                     than this become sharp creases, degrees; 180: none [30] */
} fm_subdivide_options;
FM_API fm_status fm_subdivide_options_init(fm_subdivide_options* options, size_t struct_size);
static inline void fm_subdivide_options_default(fm_subdivide_options* options) {
  fm_subdivide_options_init(options, sizeof *options);
}
/** Refines the mesh as a subdivision cage (new connectivity; UVs refined
 *  face-varying). */
FM_API fm_status fm_subdivide(fm_mesh* mesh, const fm_subdivide_options* options,
                              fm_progress_fn progress, void* user_data);

/** Fit: which surface is fitted. */
typedef enum fm_fit_surface {
  FM_FIT_SURFACE_LIMIT = 0,            /**< the limit surface */
  FM_FIT_SURFACE_REFINED = 1,          /**< the level-K points */
  FM_FIT_SURFACE_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_fit_surface;

/** Fit: what the mesh becomes. */
typedef enum fm_fit_output {
  FM_FIT_OUTPUT_CAGE = 0,             /**< the fitted cage (connectivity kept) */
  FM_FIT_OUTPUT_SURFACE = 1,          /**< its subdivision surface (new connectivity) */
  FM_FIT_OUTPUT_MAX_ENUM = 0x7fffffff /**< forces a 32-bit enum (do not use) */
} fm_fit_output;

/** Options of fm_fit (the "fit" stage). */
typedef struct fm_fit_options {
  size_t size;
  /** Mesh file to fit to (its surface meshes, in their own coordinates) when
   *  fm_fit gets no target mesh; NULL or "" otherwise [NULL]. */
  const char* target_file;
  int32_t levels;      /**< subdivision levels of the fitted surface [3] */
  int32_t scheme;      /**< fm_subdivision_scheme [AUTO] */
  int32_t boundary;    /**< fm_subdivision_boundary [EDGE_AND_CORNER] */
  int32_t surface;     /**< fm_fit_surface [LIMIT] */
  double smoothness;   /**< cage Laplacian weight against the data rows (> 0) [0.05] */
  int32_t keep_shape;  /**< regularise towards the input cage's shape [0] */
  int32_t iterations;  /**< closest-point / solve alternations, at most [20] */
  double tolerance;    /**< stop when the cage moves less than this fraction of the
                            target's diagonal [1e-7] */
  double max_distance; /**< ignore closest points farther than this fraction of the
                            target's diagonal (0 = no limit) [0] */
  int32_t output;      /**< fm_fit_output [CAGE] */
  /* appended later: older callers pass a smaller struct_size */
  int32_t two_sided;      /**< also pull the surface to the target points it does not
                               reach (target -> fit rows); 0: fit -> target only [1] */
  double target_weight;   /**< two-sided: weight of the target -> fit term against
                               fit -> target (> 0) [1] */
  int32_t surface_levels; /**< limit fits: the target is measured against the
                               triangles of levels + this (0..3) [1] */
} fm_fit_options;
FM_API fm_status fm_fit_options_init(fm_fit_options* options, size_t struct_size);
static inline void fm_fit_options_default(fm_fit_options* options) {
  fm_fit_options_init(options, sizeof *options);
}
/** Moves the mesh's vertices, as a subdivision cage, so that its subdivision
 *  surface fits `target` (an fm_mesh in the same coordinates; its faces are
 *  the target surface) or, when `target` is NULL, the file
 *  options->target_file (read like `fairmesh` reads files). Neither, or
 *  both: FM_ERROR_INVALID_ARGUMENT; an unreadable file: FM_ERROR_INPUT. */
FM_API fm_status fm_fit(fm_mesh* mesh, const fm_mesh* target, const fm_fit_options* options,
                        fm_progress_fn progress, void* user_data);

#ifdef __cplusplus
}
#endif

#endif /* FAIRMESH_FAIRMESH_H */
