#pragma once
// Shared machinery of the C API (c_api*.cpp): the handle structs, the
// exception-to-status guard, versioned-struct reading and writing, progress
// bridging, and mesh helpers used by the stage wrappers. Adding a stage means
// one c_api_<stage>.cpp that reads its options struct, converts the fm_mesh,
// calls the C++ stage inside fm_guard() and commits the result.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/core/mesh.hpp"
#include "fairmesh/core/progress.hpp"
#include "fairmesh/fairmesh.h"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/solve/constraints.hpp"
#include "fairmesh/solve/solver.hpp"

/// Per-vertex or per-corner attribute values (#elements by components).
struct fm_attribute {
  fm_domain domain = FM_DOMAIN_VERTEX;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> values;
};

struct fm_mesh {
  fairmesh::Positions V;                    // #V by 3
  std::vector<std::uint32_t> face_sizes;    // #F (always filled, 3 for triangles)
  std::vector<std::uint32_t> indices;       // sum of face_sizes
  std::vector<fm_attribute> uvs;            // 2 components each
  std::optional<fm_attribute> normals;      // 3 components, only their grouping is used
  std::vector<fairmesh::Positions> shapes;  // #V by 3 absolute positions each
  std::vector<std::uint8_t> locks;          // #V or empty
  std::vector<std::int32_t> face_groups;    // #F or empty

  // Bookkeeping of connectivity changes, relative to the mesh as created.
  int connectivity_changes = 0;
  std::size_t created_vertices = 0, created_faces = 0, created_corners = 0;
  std::vector<std::int32_t> vertex_origin, face_origin, corner_origin;  // empty: identity
  fairmesh::SparseMatrix transfer;  // #V by created_vertices; unused while no change

  // Report of the last fm_run_stage (JSON) and its metrics.
  std::string stage_report;
  std::vector<std::pair<std::string, double>> stage_metrics;

  [[nodiscard]] std::size_t vertex_count() const { return static_cast<std::size_t>(V.rows()); }
  [[nodiscard]] std::size_t face_count() const { return face_sizes.size(); }
  [[nodiscard]] std::size_t corner_count() const { return indices.size(); }
  [[nodiscard]] bool triangulated() const;
  [[nodiscard]] bool locked(std::size_t v) const { return !locks.empty() && locks[v] != 0; }
};

struct fm_problem {
  fairmesh::Problem problem;
  fairmesh::SolverOptions solver;
  std::optional<fairmesh::Optimizer> optimizer;
  bool structure_dirty = true;  // constraint structure, Laplacian or solver options changed
  bool weights_dirty = false;   // only weights changed (numeric refactor)
  int factorizations = 0, refactorizations = 0;
};

namespace fairmesh::capi {

/// A count in a message.
inline std::string str(std::size_t n) {
  return std::to_string(n);
}

/// A stage missing from this build (mapped to FM_ERROR_UNSUPPORTED).
class Unsupported : public Error {
 public:
  using Error::Error;
};

/// Builds a mesh from flat arrays (the checks of fm_mesh_create); throws.
std::unique_ptr<fm_mesh> make_mesh(const double* positions, std::size_t vertex_count,
                                   const std::uint32_t* face_sizes, std::size_t face_count,
                                   const std::uint32_t* indices, std::size_t index_count,
                                   const char* function);

/// Sets the calling thread's error message.
void set_error(const std::string& message);
void clear_error();

/// Runs `body` (returning void) and maps every exception to a status and message.
template <class F>
fm_status guard(F&& body) noexcept {
  clear_error();
  try {
    body();
    return FM_OK;
  } catch (const Unsupported& e) {
    set_error(e.what());
    return FM_ERROR_UNSUPPORTED;
  } catch (const Cancelled& e) {
    set_error(e.what());
    return FM_ERROR_CANCELLED;
  } catch (const InvalidArgument& e) {
    set_error(e.what());
    return FM_ERROR_INVALID_ARGUMENT;
  } catch (const InputError& e) {
    set_error(e.what());
    return FM_ERROR_INPUT;
  } catch (const OutputError& e) {
    set_error(e.what());
    return FM_ERROR_OUTPUT;
  } catch (const ProcessingError& e) {
    set_error(e.what());
    return FM_ERROR_PROCESSING;
  } catch (const Error& e) {
    set_error(e.what());
    return FM_ERROR_PROCESSING;
  } catch (const std::bad_alloc&) {
    set_error("out of memory");
    return FM_ERROR_OUT_OF_MEMORY;
  } catch (const std::exception& e) {
    set_error(std::string("internal error: ") + e.what());
    return FM_ERROR_INTERNAL;
  } catch (...) {
    set_error("internal error: unknown exception");
    return FM_ERROR_INTERNAL;
  }
}

/// Throws InvalidArgument("<function>: <what> is NULL") for a null pointer.
template <class T>
void require(const T* p, const char* function, const char* what) {
  if (p == nullptr) throw InvalidArgument(std::string(function) + ": " + what + " is NULL");
}

/// The mesh behind a handle; throws InvalidArgument naming `function` for NULL.
inline const fm_mesh& mesh_ref(const fm_mesh* mesh, const char* function) {
  require(mesh, function, "mesh");
  return *mesh;
}

/// Smallest `size` accepted for a versioned struct: its size in ABI version 1.
/// When fields are appended, keep this at the old size (offsetof the first new
/// field) so callers compiled against the older header keep working.
template <class T>
constexpr std::size_t min_struct_size() {
  return sizeof(T);
}

/// Checks a caller's versioned struct header. A struct larger than ours is
/// accepted when the bytes we do not know are zero (a newer caller that left
/// the newer fields at their defaults).
template <class T>
void check_struct(const T* in, const char* function, const char* what) {
  require(in, function, what);
  const std::size_t size = in->size;
  if (size < min_struct_size<T>())
    throw InvalidArgument(std::string(function) + ": " + what + " has size " +
                          std::to_string(size) + ", expected at least " +
                          std::to_string(min_struct_size<T>()) +
                          " (initialise it with its fm_*_default function)");
  if (size > sizeof(T)) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(in);
    for (std::size_t i = sizeof(T); i < size; ++i)
      if (bytes[i] != 0)
        throw InvalidArgument(std::string(function) + ": " + what +
                              " sets fields this library version (" + std::to_string(sizeof(T)) +
                              " bytes) does not know");
  }
}

/// Reads a caller's versioned struct into `out` (which holds our defaults).
/// A null `in` keeps the defaults.
template <class T>
T read_struct(const T* in, const T& defaults, const char* function, const char* what) {
  static_assert(std::is_trivially_copyable_v<T>);
  T out = defaults;
  if (in == nullptr) return out;
  check_struct(in, function, what);
  std::memcpy(static_cast<void*>(&out), in, std::min(in->size, sizeof(T)));
  out.size = sizeof(T);
  return out;
}

/// Writes `value` into a caller's versioned struct (first min(size, ours) bytes).
template <class T>
void write_struct(T* out, const T& value, const char* function, const char* what) {
  static_assert(std::is_trivially_copyable_v<T>);
  if (out == nullptr) return;
  check_struct(out, function, what);
  const std::size_t size = out->size;
  std::memcpy(static_cast<void*>(out), &value, std::min(size, sizeof(T)));
  out->size = size;
}

/// The body of an fm_*_init function: defaults into the first struct_size bytes.
template <class T>
fm_status init_struct(T* p, std::size_t struct_size, const T& defaults, const char* function) {
  return guard([&] {
    require(p, function, "the struct");
    if (struct_size < min_struct_size<T>())
      throw InvalidArgument(std::string(function) + ": struct_size " + std::to_string(struct_size) +
                            " is smaller than " + std::to_string(min_struct_size<T>()));
    auto* bytes = reinterpret_cast<unsigned char*>(p);
    if (struct_size > sizeof(T)) std::memset(bytes + sizeof(T), 0, struct_size - sizeof(T));
    std::memcpy(bytes, &defaults, sizeof(T));
    p->size = struct_size;
  });
}

/// A Progress whose reports go to the C callback; a non-zero return requests
/// cancellation (the operation stops at its next check).
Progress make_progress(fm_progress_fn callback, void* user_data);

/// Throws Cancelled if `progress` was cancelled (call before committing results,
/// so a cancelled call leaves its handle unchanged).
inline void check_cancel(const Progress& progress) {
  progress.check();
}

/// Reads `count` rows of 3 (or `components`) values into a matrix; throws
/// InputError naming `what` for NaN/Inf.
Positions read_positions(const double* data, std::size_t count, const char* function,
                         const char* what);
Positions read_positions(const float* data, std::size_t count, const char* function,
                         const char* what);
void write_positions(const Positions& V, double* out, std::size_t capacity, const char* function,
                     const char* what);
void write_positions(const Positions& V, float* out, std::size_t capacity, const char* function,
                     const char* what);

/// Throws InvalidArgument unless `capacity` >= `needed`.
void check_capacity(std::size_t capacity, std::size_t needed, const char* function,
                    const char* what);

/// The mesh's faces split into triangles (fans from corner 0), #T by 3, and for
/// each triangle the face it came from and the mesh corner of each of its
/// corners (#T by 3).
Triangles triangulate(const fm_mesh& mesh, std::vector<int>* triangle_face = nullptr,
                      Triangles* triangle_corners = nullptr);
/// Undirected polygon edges (a < b), sorted, each once.
std::vector<std::array<int, 2>> polygon_edges(const fm_mesh& mesh);
/// Offset of each face's first corner in mesh.indices (#F + 1 entries).
std::vector<std::size_t> face_offsets(const fm_mesh& mesh);

/// Per-corner wedge ids: two corners of the same vertex get the same id iff
/// all their per-corner attributes (UV layers, normals) are equal. Ids are
/// the index of the first corner of each wedge. Empty if the mesh has no
/// per-corner attributes.
std::vector<std::uint32_t> corner_wedges(const fm_mesh& mesh);

/// Records a connectivity change: the new mesh's vertices map to the previous
/// ones through `step` (#new by #previous rows, rows sum to 1), its faces and
/// corners to previous faces and corners (-1 for none). Updates the origins
/// and the transfer map relative to the created mesh.
void record_connectivity_change(fm_mesh& mesh, const SparseMatrix& step,
                                const std::vector<std::int32_t>& face_from,
                                const std::vector<std::int32_t>& corner_from,
                                std::size_t previous_vertices, std::size_t previous_faces,
                                std::size_t previous_corners);

/// Replaces the mesh's connectivity after a stage that kept some vertices
/// (`vertex_origin`: previous vertex of each new one) and built new triangles
/// F (#F' by 3) from previous faces `face_from` and previous corners
/// `corner_from` (one per new corner, row-major over F; -1 for none). Maps
/// UVs, normals, shapes (survivors keep theirs), locks and face groups, and
/// records the change.
void replace_with_subset(fm_mesh& mesh, Positions V, const Triangles& F,
                         const std::vector<int>& vertex_origin,
                         const std::vector<std::int32_t>& face_from,
                         const std::vector<std::int32_t>& corner_from);

/// A selection matrix step: row i has a single 1 at column origin[i] (#new by previous).
SparseMatrix selection_step(const std::vector<int>& origin, std::size_t previous_vertices);

/// Commits new positions of a stage that keeps connectivity. `shapes` are the
/// stage's own results for the mesh's shapes (same order), or null when the
/// stage has no morph-target support: then every shape keeps its displacement
/// from the base. Locked vertices are restored exactly (a guarantee of the C
/// API, also for stages whose passes only approximately honour pins).
void commit_positions(fm_mesh& mesh, Positions V, std::vector<Positions>* shapes = nullptr);

/// Locked vertex indices (empty without locks).
std::vector<int> locked_vertices(const fm_mesh& mesh);

/// Throws InvalidArgument unless lo <= value <= hi (enumerations in options).
void check_enum(std::int32_t value, std::int32_t lo, std::int32_t hi, const char* function,
                const char* what);

/// Reads an fm_solver_options (NULL: defaults) into SolverOptions, checking ranges.
SolverOptions read_solver_options(const fm_solver_options* options, const char* function);

/// A copy of the registration of `stage` (built-in or host stage); throws
/// Unsupported naming the stages of this build.
StageInfo find_stage_info(const char* stage, const char* fn);

/// Checks options against the stage's specs and fills in defaults (messages
/// start with "<fn>: "); throws InvalidArgument.
StageOptions validate_stage_options(const StageInfo& info, const StageOptions& given,
                                    const char* fn);

/// Runs stages[i] with validated options[i] on the mesh as one pipeline (a
/// later stage sees the mesh before an earlier connectivity change as its
/// reference, e.g. improve after simplify) and commits the result only on
/// success. `reference` (may be null) is the initial pipeline reference
/// (improve's reference surface, fit's target). Stage errors are rethrown as
/// "<fn>: <stage>: <message>". The mesh's stage report covers every stage.
void run_stages(fm_mesh& mesh, const std::vector<StageInfo>& stages,
                const std::vector<StageOptions>& options, const fm_mesh* reference,
                const Progress& progress, const char* fn);

/// Maps the shapes through `step` (#new by #previous) as displacements from the
/// base: shape' = V' + step * (shape - previous_base), with mesh.V already the new
/// base. For a selection step this copies the survivors' shape positions.
void map_shapes(fm_mesh& mesh, const SparseMatrix& step, const Positions& previous_base);

}  // namespace fairmesh::capi
