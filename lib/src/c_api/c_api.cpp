// The C API (fairmesh.h): the shared internals (errors, guards, conversions) and the version
// and error functions. The fm_mesh handle is in c_api_mesh.cpp, the optimizer (fm_problem) in
// c_api_problem.cpp, stages through the registry in c_api_stages.cpp.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "c_api/c_api_internal.hpp"
#include "fairmesh/core/version.hpp"
#include "fairmesh/solve/laplacian.hpp"
#include "geometry/polygon.hpp"

using namespace fairmesh;
using namespace fairmesh::capi;

namespace {

thread_local std::string t_error;

}  // namespace

// ====================================================================== internals

namespace fairmesh::capi {

void set_error(const std::string& message) {
  try {
    t_error = message;
  } catch (...) {
    t_error.clear();
  }
}

void clear_error() {
  t_error.clear();
}

Progress make_progress(fm_progress_fn callback, void* user_data) {
  Progress progress;
  if (callback != nullptr) {
    CancelToken token = progress.cancel;
    progress.on_progress = [callback, user_data, token](std::string_view phase,
                                                        double fraction) mutable {
      const std::string name(phase);
      if (callback(name.c_str(), std::clamp(fraction, 0.0, 1.0), user_data) != 0) token.cancel();
    };
  }
  return progress;
}

void check_capacity(std::size_t capacity, std::size_t needed, const char* function,
                    const char* what) {
  if (capacity < needed)
    throw InvalidArgument(std::string(function) + ": " + what + " has room for " + str(capacity) +
                          ", " + str(needed) + " needed");
}

namespace {
template <class T>
Positions read_rows(const T* data, std::size_t count, const char* function, const char* what) {
  if (count > 0) require(data, function, what);
  Positions V(static_cast<Eigen::Index>(count), 3);
  for (std::size_t i = 0; i < count; ++i)
    for (int k = 0; k < 3; ++k) {
      const double x = static_cast<double>(data[3 * i + static_cast<std::size_t>(k)]);
      if (!std::isfinite(x))
        throw InputError(std::string(function) + ": " + what + " of vertex " + str(i) +
                         " is not finite");
      V(static_cast<Eigen::Index>(i), k) = x;
    }
  return V;
}

template <class T>
void write_rows(const Positions& V, T* out, std::size_t capacity, const char* function,
                const char* what) {
  require(out, function, what);
  check_capacity(capacity, static_cast<std::size_t>(V.rows()), function, what);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (int k = 0; k < 3; ++k) out[3 * i + k] = static_cast<T>(V(i, k));
}
}  // namespace

Positions read_positions(const double* data, std::size_t count, const char* function,
                         const char* what) {
  return read_rows(data, count, function, what);
}
Positions read_positions(const float* data, std::size_t count, const char* function,
                         const char* what) {
  return read_rows(data, count, function, what);
}
void write_positions(const Positions& V, double* out, std::size_t capacity, const char* function,
                     const char* what) {
  write_rows(V, out, capacity, function, what);
}
void write_positions(const Positions& V, float* out, std::size_t capacity, const char* function,
                     const char* what) {
  write_rows(V, out, capacity, function, what);
}

std::vector<std::size_t> face_offsets(const fm_mesh& mesh) {
  std::vector<std::size_t> offsets(mesh.face_count() + 1, 0);
  for (std::size_t f = 0; f < mesh.face_count(); ++f)
    offsets[f + 1] = offsets[f] + mesh.face_sizes[f];
  return offsets;
}

Triangles triangulate(const fm_mesh& mesh, std::vector<int>* triangle_face,
                      Triangles* triangle_corners) {
  std::size_t count = 0;
  for (auto n : mesh.face_sizes) count += n - 2;
  Triangles F(static_cast<Eigen::Index>(count), 3);
  if (triangle_face) triangle_face->assign(count, 0);
  if (triangle_corners) triangle_corners->resize(static_cast<Eigen::Index>(count), 3);
  if (mesh.face_sizes.empty()) return F;  // (an empty list would mean triangles below)
  std::size_t t = 0;
  auto emit = [&](std::size_t f, std::size_t c0, std::size_t c1, std::size_t c2) {
    const auto row = static_cast<Eigen::Index>(t++);
    F.row(row) << static_cast<int>(mesh.indices[c0]), static_cast<int>(mesh.indices[c1]),
        static_cast<int>(mesh.indices[c2]);
    if (triangle_face) (*triangle_face)[static_cast<std::size_t>(row)] = static_cast<int>(f);
    if (triangle_corners)
      triangle_corners->row(row) << static_cast<int>(c0), static_cast<int>(c1),
          static_cast<int>(c2);
  };
  detail::for_each_fan_triangle(mesh.face_sizes, mesh.indices.size(), emit);
  return F;
}

std::vector<std::array<int, 2>> polygon_edges(const fm_mesh& mesh) {
  std::vector<std::array<int, 2>> edges;
  edges.reserve(mesh.corner_count());
  std::size_t corner = 0;
  for (std::size_t f = 0; f < mesh.face_count(); ++f) {
    const std::uint32_t n = mesh.face_sizes[f];
    for (std::uint32_t k = 0; k < n; ++k) {
      const int a = static_cast<int>(mesh.indices[corner + k]);
      const int b = static_cast<int>(mesh.indices[corner + (k + 1) % n]);
      edges.push_back({std::min(a, b), std::max(a, b)});
    }
    corner += n;
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

std::vector<std::uint32_t> corner_wedges(const fm_mesh& mesh) {
  std::vector<const fm_attribute*> corner_attributes;
  for (const auto& uv : mesh.uvs)
    if (uv.domain == FM_DOMAIN_CORNER) corner_attributes.push_back(&uv);
  if (mesh.normals && mesh.normals->domain == FM_DOMAIN_CORNER)
    corner_attributes.push_back(&*mesh.normals);
  if (corner_attributes.empty()) return {};
  // Corners of each vertex; a corner joins the first earlier corner of its
  // vertex with identical values (valences are small: quadratic is fine).
  std::vector<std::vector<std::uint32_t>> corners_of(mesh.vertex_count());
  for (std::size_t c = 0; c < mesh.corner_count(); ++c)
    corners_of[mesh.indices[c]].push_back(static_cast<std::uint32_t>(c));
  std::vector<std::uint32_t> wedge(mesh.corner_count());
  for (const auto& corners : corners_of)
    for (std::size_t i = 0; i < corners.size(); ++i) {
      wedge[corners[i]] = corners[i];
      for (std::size_t j = 0; j < i; ++j) {
        if (wedge[corners[j]] != corners[j]) continue;  // only wedge representatives
        bool same = true;
        for (const fm_attribute* a : corner_attributes)
          if (a->values.row(corners[i]) != a->values.row(corners[j])) {
            same = false;
            break;
          }
        if (same) {
          wedge[corners[i]] = corners[j];
          break;
        }
      }
    }
  return wedge;
}

SparseMatrix selection_step(const std::vector<int>& origin, std::size_t previous_vertices) {
  SparseMatrix S(static_cast<Eigen::Index>(origin.size()),
                 static_cast<Eigen::Index>(previous_vertices));
  S.reserve(Eigen::VectorXi::Ones(static_cast<Eigen::Index>(origin.size())));
  for (std::size_t i = 0; i < origin.size(); ++i)
    S.insert(static_cast<Eigen::Index>(i), origin[i]) = 1.0;
  S.makeCompressed();
  return S;
}

void record_connectivity_change(fm_mesh& mesh, const SparseMatrix& step,
                                const std::vector<std::int32_t>& face_from,
                                const std::vector<std::int32_t>& corner_from,
                                std::size_t previous_vertices, std::size_t previous_faces,
                                std::size_t previous_corners) {
  // Compose with the previous map (identity before the first change).
  if (mesh.connectivity_changes == 0) {
    mesh.transfer = step;
  } else {
    SparseMatrix composed = step * mesh.transfer;
    mesh.transfer = std::move(composed);
  }
  mesh.transfer.prune(0.0);
  // Vertex origin: a new vertex is a created vertex if its row is a single 1.
  std::vector<std::int32_t> vo(static_cast<std::size_t>(mesh.transfer.rows()), -1);
  for (Eigen::Index r = 0; r < mesh.transfer.rows(); ++r) {
    SparseMatrix::InnerIterator it(mesh.transfer, r);
    if (!it) continue;
    const auto col = it.col();
    const double value = it.value();
    ++it;
    if (!it && value == 1.0) vo[static_cast<std::size_t>(r)] = static_cast<std::int32_t>(col);
  }
  mesh.vertex_origin = std::move(vo);
  auto compose = [](const std::vector<std::int32_t>& from, const std::vector<std::int32_t>& older,
                    std::size_t previous) {
    std::vector<std::int32_t> out(from.size(), -1);
    for (std::size_t i = 0; i < from.size(); ++i) {
      const std::int32_t p = from[i];
      if (p < 0 || static_cast<std::size_t>(p) >= previous) continue;
      out[i] = older.empty() ? p : older[static_cast<std::size_t>(p)];
    }
    return out;
  };
  mesh.face_origin = compose(face_from, mesh.face_origin, previous_faces);
  mesh.corner_origin = compose(corner_from, mesh.corner_origin, previous_corners);
  (void)previous_vertices;
  ++mesh.connectivity_changes;
}

void replace_with_subset(fm_mesh& mesh, Positions V, const Triangles& F,
                         const std::vector<int>& vertex_origin,
                         const std::vector<std::int32_t>& face_from,
                         const std::vector<std::int32_t>& corner_from) {
  const std::size_t nv = static_cast<std::size_t>(V.rows());
  const std::size_t nf = static_cast<std::size_t>(F.rows());
  if (vertex_origin.size() != nv || face_from.size() != nf || corner_from.size() != 3 * nf)
    throw ProcessingError("internal: inconsistent origin maps after a connectivity change");
  auto pick_rows = [](const fm_attribute& a, const auto& from) {
    fm_attribute out;
    out.domain = a.domain;
    out.values.setZero(static_cast<Eigen::Index>(from.size()), a.values.cols());
    for (std::size_t i = 0; i < from.size(); ++i)
      if (from[i] >= 0) out.values.row(static_cast<Eigen::Index>(i)) = a.values.row(from[i]);
    return out;
  };
  auto remap = [&](const fm_attribute& a) {
    return a.domain == FM_DOMAIN_VERTEX ? pick_rows(a, vertex_origin) : pick_rows(a, corner_from);
  };
  std::vector<fm_attribute> uvs;
  for (const auto& uv : mesh.uvs) uvs.push_back(remap(uv));
  std::optional<fm_attribute> normals;
  if (mesh.normals) normals = remap(*mesh.normals);
  std::vector<Positions> shapes;
  for (const auto& s : mesh.shapes) {
    Positions S(static_cast<Eigen::Index>(nv), 3);
    for (std::size_t i = 0; i < nv; ++i)
      S.row(static_cast<Eigen::Index>(i)) = s.row(vertex_origin[i]);
    shapes.push_back(std::move(S));
  }
  std::vector<std::uint8_t> locks;
  if (!mesh.locks.empty())
    for (int o : vertex_origin) locks.push_back(mesh.locks[static_cast<std::size_t>(o)]);
  std::vector<std::int32_t> groups;
  if (!mesh.face_groups.empty())
    for (std::int32_t f : face_from)
      groups.push_back(f >= 0 ? mesh.face_groups[static_cast<std::size_t>(f)] : 0);
  const SparseMatrix step = selection_step(vertex_origin, mesh.vertex_count());
  const std::size_t pv = mesh.vertex_count(), pf = mesh.face_count(), pc = mesh.corner_count();
  // Commit (nothing above modified the mesh).
  mesh.V = std::move(V);
  mesh.face_sizes.assign(nf, 3);
  mesh.indices.resize(3 * nf);
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      mesh.indices[3 * f + static_cast<std::size_t>(k)] =
          static_cast<std::uint32_t>(F(static_cast<Eigen::Index>(f), k));
  mesh.uvs = std::move(uvs);
  mesh.normals = std::move(normals);
  mesh.shapes = std::move(shapes);
  mesh.locks = std::move(locks);
  mesh.face_groups = std::move(groups);
  record_connectivity_change(mesh, step, face_from, corner_from, pv, pf, pc);
}

void map_shapes(fm_mesh& mesh, const SparseMatrix& step, const Positions& previous_base) {
  for (auto& shape : mesh.shapes) {
    Positions d = shape - previous_base;
    Positions mapped = mesh.V + step * d;
    shape = std::move(mapped);
  }
}

void commit_positions(fm_mesh& mesh, Positions V, std::vector<Positions>* shapes) {
  if (V.rows() != mesh.V.rows())
    throw ProcessingError("internal: a stage returned " + str(static_cast<std::size_t>(V.rows())) +
                          " positions for " + str(mesh.vertex_count()) + " vertices");
  std::vector<Positions> new_shapes;
  new_shapes.reserve(mesh.shapes.size());
  for (std::size_t k = 0; k < mesh.shapes.size(); ++k) {
    if (shapes)
      new_shapes.push_back(std::move((*shapes)[k]));
    else
      new_shapes.push_back(mesh.shapes[k] + (V - mesh.V));
  }
  for (int v : locked_vertices(mesh)) {
    V.row(v) = mesh.V.row(v);
    for (std::size_t k = 0; k < new_shapes.size(); ++k)
      new_shapes[k].row(v) = mesh.shapes[k].row(v);
  }
  mesh.V = std::move(V);
  mesh.shapes = std::move(new_shapes);
}

std::vector<int> locked_vertices(const fm_mesh& mesh) {
  std::vector<int> out;
  for (std::size_t v = 0; v < mesh.locks.size(); ++v)
    if (mesh.locks[v]) out.push_back(static_cast<int>(v));
  return out;
}

void check_enum(std::int32_t value, std::int32_t lo, std::int32_t hi, const char* function,
                const char* what) {
  if (value < lo || value > hi)
    throw InvalidArgument(std::string(function) + ": unknown " + what + " " +
                          std::to_string(value));
}

}  // namespace fairmesh::capi

bool fm_mesh::triangulated() const {
  return std::all_of(face_sizes.begin(), face_sizes.end(), [](std::uint32_t n) { return n == 3; });
}

// ====================================================================== version, errors

// Definitions of the functions declared extern "C" in fairmesh.h (their
// linkage comes from the declarations).

FM_API const char* fm_version(int* major, int* minor, int* patch) {
  if (major) *major = version_major;
  if (minor) *minor = version_minor;
  if (patch) *patch = version_patch;
  return version_string;
}

FM_API int fm_abi_version(void) {
  return FM_ABI_VERSION;
}

FM_API const char* fm_last_error_message(void) {
  return t_error.c_str();
}

FM_API const char* fm_status_string(fm_status status) {
  switch (status) {
    case FM_OK:
      return "FM_OK";
    case FM_ERROR_INVALID_ARGUMENT:
      return "FM_ERROR_INVALID_ARGUMENT";
    case FM_ERROR_INPUT:
      return "FM_ERROR_INPUT";
    case FM_ERROR_PROCESSING:
      return "FM_ERROR_PROCESSING";
    case FM_ERROR_OUTPUT:
      return "FM_ERROR_OUTPUT";
    case FM_ERROR_CANCELLED:
      return "FM_ERROR_CANCELLED";
    case FM_ERROR_OUT_OF_MEMORY:
      return "FM_ERROR_OUT_OF_MEMORY";
    case FM_ERROR_UNSUPPORTED:
      return "FM_ERROR_UNSUPPORTED";
    case FM_ERROR_INTERNAL:
      return "FM_ERROR_INTERNAL";
    case FM_STATUS_MAX_ENUM:
      break;
  }
  return "FM_ERROR_UNKNOWN";
}
