// The C API (fairmesh.h): errors, version, the fm_mesh handle and the
// optimizer (fm_problem). Stages run through the registry in c_api_stages.cpp.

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
#include "fairmesh/solve/laplacian.hpp"
#include "fairmesh/core/version.hpp"

using namespace fairmesh;
using namespace fairmesh::capi;

namespace {

thread_local std::string t_error;

std::string str(std::size_t n) {
  return std::to_string(n);
}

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
  std::size_t t = 0, corner = 0;
  for (std::size_t f = 0; f < mesh.face_count(); ++f) {
    const std::uint32_t n = mesh.face_sizes[f];
    for (std::uint32_t k = 1; k + 1 < n; ++k, ++t) {
      const auto row = static_cast<Eigen::Index>(t);
      F.row(row) << static_cast<int>(mesh.indices[corner]),
          static_cast<int>(mesh.indices[corner + k]),
          static_cast<int>(mesh.indices[corner + k + 1]);
      if (triangle_face) (*triangle_face)[t] = static_cast<int>(f);
      if (triangle_corners)
        triangle_corners->row(row) << static_cast<int>(corner), static_cast<int>(corner + k),
            static_cast<int>(corner + k + 1);
    }
    corner += n;
  }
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

// ====================================================================== mesh

namespace {

template <class T>
std::unique_ptr<fm_mesh> make_mesh_impl(const T* positions, std::size_t vertex_count,
                                        const std::uint32_t* face_sizes, std::size_t face_count,
                                        const std::uint32_t* indices, std::size_t index_count,
                                        const char* fn) {
  {
    if (vertex_count > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      throw InvalidArgument(std::string(fn) + ": " + str(vertex_count) +
                            " vertices exceed the supported 2^31 - 1");
    if (index_count > 0) require(indices, fn, "indices");
    auto m = std::make_unique<fm_mesh>();
    if (face_sizes == nullptr) {
      if (index_count != 3 * face_count)
        throw InvalidArgument(std::string(fn) + ": " + str(index_count) + " indices for " +
                              str(face_count) + " triangles (face_sizes is NULL: expected " +
                              str(3 * face_count) + ")");
      m->face_sizes.assign(face_count, 3);
    } else {
      m->face_sizes.assign(face_sizes, face_sizes + face_count);
      std::size_t total = 0;
      for (std::size_t f = 0; f < face_count; ++f) {
        if (face_sizes[f] < 3)
          throw InvalidArgument(std::string(fn) + ": face " + str(f) + " has " +
                                str(face_sizes[f]) + " corners (at least 3 needed)");
        total += face_sizes[f];
      }
      if (total != index_count)
        throw InvalidArgument(std::string(fn) + ": the face sizes add up to " + str(total) +
                              " corners but " + str(index_count) + " indices were given");
    }
    m->indices.assign(indices, indices + index_count);
    std::size_t corner = 0;
    for (std::size_t f = 0; f < face_count; ++f) {
      const std::uint32_t n = m->face_sizes[f];
      for (std::uint32_t k = 0; k < n; ++k) {
        const std::uint32_t v = m->indices[corner + k];
        if (v >= vertex_count)
          throw InvalidArgument(std::string(fn) + ": face " + str(f) + " references vertex " +
                                str(v) + " (the mesh has " + str(vertex_count) + " vertices)");
        for (std::uint32_t j = 0; j < k; ++j)
          if (m->indices[corner + j] == v)
            throw InvalidArgument(std::string(fn) + ": face " + str(f) + " uses vertex " + str(v) +
                                  " twice");
      }
      corner += n;
    }
    m->V = read_positions(positions, vertex_count, fn, "position");
    m->created_vertices = vertex_count;
    m->created_faces = face_count;
    m->created_corners = index_count;
    return m;
  }
}

template <class T>
fm_status create_mesh(const T* positions, std::size_t vertex_count, const std::uint32_t* face_sizes,
                      std::size_t face_count, const std::uint32_t* indices, std::size_t index_count,
                      fm_mesh** out, const char* fn) {
  return guard([&] {
    require(out, fn, "out");
    *out = nullptr;
    *out = make_mesh_impl(positions, vertex_count, face_sizes, face_count, indices, index_count, fn)
               .release();
  });
}

const fm_mesh& mesh_ref(const fm_mesh* mesh, const char* fn) {
  require(mesh, fn, "mesh");
  return *mesh;
}

template <class T>
fm_status add_uvs(fm_mesh* mesh, const T* uvs, std::size_t count, fm_domain domain,
                  std::size_t* index, const char* fn) {
  return guard([&] {
    require(mesh, fn, "mesh");
    if (domain != FM_DOMAIN_VERTEX && domain != FM_DOMAIN_CORNER)
      throw InvalidArgument(std::string(fn) + ": unknown domain " + str(domain));
    const std::size_t expected =
        domain == FM_DOMAIN_VERTEX ? mesh->vertex_count() : mesh->corner_count();
    if (count != expected)
      throw InvalidArgument(std::string(fn) + ": " + str(count) + " UVs for " + str(expected) +
                            (domain == FM_DOMAIN_VERTEX ? " vertices" : " corners"));
    if (count > 0) require(uvs, fn, "uvs");
    fm_attribute a;
    a.domain = domain;
    a.values.resize(static_cast<Eigen::Index>(count), 2);
    for (std::size_t i = 0; i < count; ++i)
      for (int k = 0; k < 2; ++k) {
        const double x = static_cast<double>(uvs[2 * i + static_cast<std::size_t>(k)]);
        if (!std::isfinite(x))
          throw InputError(std::string(fn) + ": UV " + str(i) + " is not finite");
        a.values(static_cast<Eigen::Index>(i), k) = x;
      }
    mesh->uvs.push_back(std::move(a));
    if (index) *index = mesh->uvs.size() - 1;
  });
}

template <class T>
fm_status get_uvs(const fm_mesh* mesh, std::size_t layer, T* out, std::size_t capacity,
                  const char* fn) {
  return guard([&] {
    const fm_mesh& m = mesh_ref(mesh, fn);
    if (layer >= m.uvs.size())
      throw InvalidArgument(std::string(fn) + ": UV layer " + str(layer) + " does not exist (" +
                            str(m.uvs.size()) + " layers)");
    require(out, fn, "out");
    const auto& values = m.uvs[layer].values;
    check_capacity(capacity, static_cast<std::size_t>(values.rows()), fn, "out");
    for (Eigen::Index i = 0; i < values.rows(); ++i)
      for (int k = 0; k < 2; ++k) out[2 * i + k] = static_cast<T>(values(i, k));
  });
}

template <class T>
fm_status add_shape(fm_mesh* mesh, const T* positions, std::size_t vertex_count, std::size_t* index,
                    const char* fn) {
  return guard([&] {
    require(mesh, fn, "mesh");
    if (vertex_count != mesh->vertex_count())
      throw InvalidArgument(std::string(fn) + ": " + str(vertex_count) + " shape positions for " +
                            str(mesh->vertex_count()) + " vertices");
    Positions S = read_positions(positions, vertex_count, fn, "shape position");
    mesh->shapes.push_back(std::move(S));
    if (index) *index = mesh->shapes.size() - 1;
  });
}

template <class T>
fm_status get_shape(const fm_mesh* mesh, std::size_t shape, T* out, std::size_t capacity,
                    const char* fn) {
  return guard([&] {
    const fm_mesh& m = mesh_ref(mesh, fn);
    if (shape >= m.shapes.size())
      throw InvalidArgument(std::string(fn) + ": shape " + str(shape) + " does not exist (" +
                            str(m.shapes.size()) + " shapes)");
    write_positions(m.shapes[shape], out, capacity, fn, "out");
  });
}

template <class T>
fm_status set_positions(fm_mesh* mesh, const T* positions, std::size_t vertex_count,
                        const char* fn) {
  return guard([&] {
    require(mesh, fn, "mesh");
    if (vertex_count != mesh->vertex_count())
      throw InvalidArgument(std::string(fn) + ": " + str(vertex_count) + " positions for " +
                            str(mesh->vertex_count()) + " vertices");
    mesh->V = read_positions(positions, vertex_count, fn, "position");
  });
}

template <class T>
fm_status transfer(const fm_mesh* mesh, const T* source, std::size_t source_count,
                   std::size_t components, T* out, std::size_t capacity, const char* fn) {
  return guard([&] {
    const fm_mesh& m = mesh_ref(mesh, fn);
    if (source_count != m.created_vertices)
      throw InvalidArgument(std::string(fn) + ": " + str(source_count) +
                            " source vertices, the mesh was created with " +
                            str(m.created_vertices));
    if (components == 0) throw InvalidArgument(std::string(fn) + ": components is 0");
    if (source_count > 0) require(source, fn, "source");
    require(out, fn, "out");
    check_capacity(capacity, m.vertex_count(), fn, "out");
    const auto c = static_cast<Eigen::Index>(components);
    using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    Matrix in(static_cast<Eigen::Index>(source_count), c);
    for (Eigen::Index i = 0; i < in.rows(); ++i)
      for (Eigen::Index k = 0; k < c; ++k) in(i, k) = static_cast<double>(source[i * c + k]);
    Matrix result = m.connectivity_changes == 0 ? in : Matrix(m.transfer * in);
    for (Eigen::Index i = 0; i < result.rows(); ++i)
      for (Eigen::Index k = 0; k < c; ++k) out[i * c + k] = static_cast<T>(result(i, k));
  });
}

fm_status get_origin(const fm_mesh* mesh, std::int32_t* out, std::size_t capacity,
                     std::size_t count, const std::vector<std::int32_t>& origin, const char* fn) {
  return guard([&] {
    require(out, fn, "out");
    check_capacity(capacity, count, fn, "out");
    for (std::size_t i = 0; i < count; ++i)
      out[i] = origin.empty() ? static_cast<std::int32_t>(i) : origin[i];
    (void)mesh;
  });
}

}  // namespace

std::unique_ptr<fm_mesh> fairmesh::capi::make_mesh(const double* positions,
                                                   std::size_t vertex_count,
                                                   const std::uint32_t* face_sizes,
                                                   std::size_t face_count,
                                                   const std::uint32_t* indices,
                                                   std::size_t index_count, const char* function) {
  return make_mesh_impl(positions, vertex_count, face_sizes, face_count, indices, index_count,
                        function);
}

FM_API fm_status fm_mesh_create(const double* positions, size_t vertex_count,
                                const uint32_t* face_sizes, size_t face_count,
                                const uint32_t* indices, size_t index_count, fm_mesh** out) {
  return create_mesh(positions, vertex_count, face_sizes, face_count, indices, index_count, out,
                     "fm_mesh_create");
}

FM_API fm_status fm_mesh_create_f(const float* positions, size_t vertex_count,
                                  const uint32_t* face_sizes, size_t face_count,
                                  const uint32_t* indices, size_t index_count, fm_mesh** out) {
  return create_mesh(positions, vertex_count, face_sizes, face_count, indices, index_count, out,
                     "fm_mesh_create_f");
}

FM_API fm_status fm_mesh_clone(const fm_mesh* mesh, fm_mesh** out) {
  return guard([&] {
    require(out, "fm_mesh_clone", "out");
    *out = nullptr;
    *out = new fm_mesh(mesh_ref(mesh, "fm_mesh_clone"));
  });
}

FM_API void fm_mesh_destroy(fm_mesh* mesh) {
  delete mesh;
}

FM_API fm_status fm_mesh_info_init(fm_mesh_info* info, size_t struct_size) {
  fm_mesh_info d{};
  return init_struct(info, struct_size, d, "fm_mesh_info_init");
}

FM_API fm_status fm_mesh_get_info(const fm_mesh* mesh, fm_mesh_info* info) {
  return guard([&] {
    const fm_mesh& m = mesh_ref(mesh, "fm_mesh_get_info");
    require(info, "fm_mesh_get_info", "info");
    fm_mesh_info r{};
    r.size = sizeof r;
    r.vertex_count = m.vertex_count();
    r.face_count = m.face_count();
    r.index_count = m.corner_count();
    r.uv_layer_count = m.uvs.size();
    r.shape_count = m.shapes.size();
    r.triangulated = m.triangulated() ? 1 : 0;
    r.has_normals = m.normals ? 1 : 0;
    r.normal_domain = m.normals ? m.normals->domain : FM_DOMAIN_VERTEX;
    r.has_vertex_locks = m.locks.empty() ? 0 : 1;
    r.connectivity_changes = m.connectivity_changes;
    write_struct(info, r, "fm_mesh_get_info", "info");
  });
}

FM_API fm_status fm_mesh_set_positions(fm_mesh* mesh, const double* positions,
                                       size_t vertex_count) {
  return set_positions(mesh, positions, vertex_count, "fm_mesh_set_positions");
}
FM_API fm_status fm_mesh_set_positions_f(fm_mesh* mesh, const float* positions,
                                         size_t vertex_count) {
  return set_positions(mesh, positions, vertex_count, "fm_mesh_set_positions_f");
}

FM_API fm_status fm_mesh_get_positions(const fm_mesh* mesh, double* out, size_t vertex_capacity) {
  return guard([&] {
    write_positions(mesh_ref(mesh, "fm_mesh_get_positions").V, out, vertex_capacity,
                    "fm_mesh_get_positions", "out");
  });
}
FM_API fm_status fm_mesh_get_positions_f(const fm_mesh* mesh, float* out, size_t vertex_capacity) {
  return guard([&] {
    write_positions(mesh_ref(mesh, "fm_mesh_get_positions_f").V, out, vertex_capacity,
                    "fm_mesh_get_positions_f", "out");
  });
}

FM_API fm_status fm_mesh_get_faces(const fm_mesh* mesh, uint32_t* face_sizes, size_t face_capacity,
                                   uint32_t* indices, size_t index_capacity) {
  return guard([&] {
    const char* fn = "fm_mesh_get_faces";
    const fm_mesh& m = mesh_ref(mesh, fn);
    if (!face_sizes && !indices)
      throw InvalidArgument(std::string(fn) + ": face_sizes and indices are both NULL");
    if (face_sizes) check_capacity(face_capacity, m.face_count(), fn, "face_sizes");
    if (indices) check_capacity(index_capacity, m.corner_count(), fn, "indices");
    if (face_sizes) std::copy(m.face_sizes.begin(), m.face_sizes.end(), face_sizes);
    if (indices) std::copy(m.indices.begin(), m.indices.end(), indices);
  });
}

FM_API fm_status fm_mesh_add_uvs(fm_mesh* mesh, const double* uvs, size_t count, fm_domain domain,
                                 size_t* index) {
  return add_uvs(mesh, uvs, count, domain, index, "fm_mesh_add_uvs");
}
FM_API fm_status fm_mesh_add_uvs_f(fm_mesh* mesh, const float* uvs, size_t count, fm_domain domain,
                                   size_t* index) {
  return add_uvs(mesh, uvs, count, domain, index, "fm_mesh_add_uvs_f");
}
FM_API fm_status fm_mesh_get_uvs(const fm_mesh* mesh, size_t layer, double* out, size_t capacity) {
  return get_uvs(mesh, layer, out, capacity, "fm_mesh_get_uvs");
}
FM_API fm_status fm_mesh_get_uvs_f(const fm_mesh* mesh, size_t layer, float* out, size_t capacity) {
  return get_uvs(mesh, layer, out, capacity, "fm_mesh_get_uvs_f");
}
FM_API fm_status fm_mesh_get_uv_domain(const fm_mesh* mesh, size_t layer, fm_domain* domain) {
  return guard([&] {
    const fm_mesh& m = mesh_ref(mesh, "fm_mesh_get_uv_domain");
    require(domain, "fm_mesh_get_uv_domain", "domain");
    if (layer >= m.uvs.size())
      throw InvalidArgument("fm_mesh_get_uv_domain: UV layer " + str(layer) + " does not exist");
    *domain = m.uvs[layer].domain;
  });
}

FM_API fm_status fm_mesh_set_normals(fm_mesh* mesh, const double* normals, size_t count,
                                     fm_domain domain) {
  return guard([&] {
    const char* fn = "fm_mesh_set_normals";
    require(mesh, fn, "mesh");
    if (normals == nullptr) {
      mesh->normals.reset();
      return;
    }
    if (domain != FM_DOMAIN_VERTEX && domain != FM_DOMAIN_CORNER)
      throw InvalidArgument(std::string(fn) + ": unknown domain " + str(domain));
    const std::size_t expected =
        domain == FM_DOMAIN_VERTEX ? mesh->vertex_count() : mesh->corner_count();
    if (count != expected)
      throw InvalidArgument(std::string(fn) + ": " + str(count) + " normals for " + str(expected) +
                            (domain == FM_DOMAIN_VERTEX ? " vertices" : " corners"));
    fm_attribute a;
    a.domain = domain;
    a.values = read_positions(normals, count, fn, "normal");
    mesh->normals = std::move(a);
  });
}

FM_API fm_status fm_mesh_compute_normals(const fm_mesh* mesh, fm_domain domain, double* out,
                                         size_t capacity) {
  return guard([&] {
    const char* fn = "fm_mesh_compute_normals";
    const fm_mesh& m = mesh_ref(mesh, fn);
    require(out, fn, "out");
    if (domain != FM_DOMAIN_VERTEX && domain != FM_DOMAIN_CORNER)
      throw InvalidArgument(std::string(fn) + ": unknown domain " + str(domain));
    // Newell normal of every face: its length is twice the polygon's area.
    const auto offsets = face_offsets(m);
    std::vector<Eigen::RowVector3d> face_normal(m.face_count(), Eigen::RowVector3d::Zero());
    for (std::size_t f = 0; f < m.face_count(); ++f) {
      const std::uint32_t n = m.face_sizes[f];
      Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
      for (std::uint32_t k = 0; k < n; ++k) {
        const Eigen::RowVector3d a = m.V.row(m.indices[offsets[f] + k]);
        const Eigen::RowVector3d b = m.V.row(m.indices[offsets[f] + (k + 1) % n]);
        sum += a.cross(b);
      }
      face_normal[f] = 0.5 * sum;
    }
    auto unit = [](Eigen::RowVector3d v) {
      const double len = v.norm();
      return len > 0 && std::isfinite(len) ? Eigen::RowVector3d(v / len)
                                           : Eigen::RowVector3d::Zero();
    };
    if (domain == FM_DOMAIN_VERTEX) {
      check_capacity(capacity, m.vertex_count(), fn, "out");
      Positions N = Positions::Zero(m.V.rows(), 3);
      for (std::size_t f = 0; f < m.face_count(); ++f)
        for (std::size_t c = offsets[f]; c < offsets[f + 1]; ++c)
          N.row(m.indices[c]) += face_normal[f];
      for (Eigen::Index v = 0; v < N.rows(); ++v) N.row(v) = unit(N.row(v));
      write_positions(N, out, capacity, fn, "out");
      return;
    }
    check_capacity(capacity, m.corner_count(), fn, "out");
    // Per corner: average over the corners of the same vertex whose input
    // normals are equal (all of them without per-corner input normals).
    const bool grouped = m.normals && m.normals->domain == FM_DOMAIN_CORNER;
    std::vector<std::size_t> corner_face(m.corner_count());
    for (std::size_t f = 0; f < m.face_count(); ++f)
      for (std::size_t c = offsets[f]; c < offsets[f + 1]; ++c) corner_face[c] = f;
    std::vector<std::vector<std::size_t>> corners_of(m.vertex_count());
    for (std::size_t c = 0; c < m.corner_count(); ++c) corners_of[m.indices[c]].push_back(c);
    Positions N(static_cast<Eigen::Index>(m.corner_count()), 3);
    for (const auto& corners : corners_of)
      for (std::size_t c : corners) {
        Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
        for (std::size_t d : corners)
          if (!grouped || m.normals->values.row(static_cast<Eigen::Index>(c)) ==
                              m.normals->values.row(static_cast<Eigen::Index>(d)))
            sum += face_normal[corner_face[d]];
        N.row(static_cast<Eigen::Index>(c)) = unit(sum);
      }
    write_positions(N, out, capacity, fn, "out");
  });
}

FM_API fm_status fm_mesh_add_shape(fm_mesh* mesh, const double* positions, size_t vertex_count,
                                   size_t* index) {
  return add_shape(mesh, positions, vertex_count, index, "fm_mesh_add_shape");
}
FM_API fm_status fm_mesh_add_shape_f(fm_mesh* mesh, const float* positions, size_t vertex_count,
                                     size_t* index) {
  return add_shape(mesh, positions, vertex_count, index, "fm_mesh_add_shape_f");
}
FM_API fm_status fm_mesh_get_shape(const fm_mesh* mesh, size_t shape, double* out,
                                   size_t vertex_capacity) {
  return get_shape(mesh, shape, out, vertex_capacity, "fm_mesh_get_shape");
}
FM_API fm_status fm_mesh_get_shape_f(const fm_mesh* mesh, size_t shape, float* out,
                                     size_t vertex_capacity) {
  return get_shape(mesh, shape, out, vertex_capacity, "fm_mesh_get_shape_f");
}

FM_API fm_status fm_mesh_set_vertex_locks(fm_mesh* mesh, const uint8_t* locked,
                                          size_t vertex_count) {
  return guard([&] {
    const char* fn = "fm_mesh_set_vertex_locks";
    require(mesh, fn, "mesh");
    if (locked == nullptr) {
      mesh->locks.clear();
      return;
    }
    if (vertex_count != mesh->vertex_count())
      throw InvalidArgument(std::string(fn) + ": " + str(vertex_count) + " locks for " +
                            str(mesh->vertex_count()) + " vertices");
    mesh->locks.assign(locked, locked + vertex_count);
  });
}

FM_API fm_status fm_mesh_set_face_groups(fm_mesh* mesh, const int32_t* groups, size_t face_count) {
  return guard([&] {
    const char* fn = "fm_mesh_set_face_groups";
    require(mesh, fn, "mesh");
    if (groups == nullptr) {
      mesh->face_groups.clear();
      return;
    }
    if (face_count != mesh->face_count())
      throw InvalidArgument(std::string(fn) + ": " + str(face_count) + " groups for " +
                            str(mesh->face_count()) + " faces");
    mesh->face_groups.assign(groups, groups + face_count);
  });
}

FM_API fm_status fm_mesh_get_vertex_origin(const fm_mesh* mesh, int32_t* out, size_t capacity) {
  if (!mesh) return guard([] { throw InvalidArgument("fm_mesh_get_vertex_origin: mesh is NULL"); });
  return get_origin(mesh, out, capacity, mesh->vertex_count(), mesh->vertex_origin,
                    "fm_mesh_get_vertex_origin");
}
FM_API fm_status fm_mesh_get_face_origin(const fm_mesh* mesh, int32_t* out, size_t capacity) {
  if (!mesh) return guard([] { throw InvalidArgument("fm_mesh_get_face_origin: mesh is NULL"); });
  return get_origin(mesh, out, capacity, mesh->face_count(), mesh->face_origin,
                    "fm_mesh_get_face_origin");
}
FM_API fm_status fm_mesh_get_corner_origin(const fm_mesh* mesh, int32_t* out, size_t capacity) {
  if (!mesh) return guard([] { throw InvalidArgument("fm_mesh_get_corner_origin: mesh is NULL"); });
  return get_origin(mesh, out, capacity, mesh->corner_count(), mesh->corner_origin,
                    "fm_mesh_get_corner_origin");
}

FM_API fm_status fm_mesh_transfer_vertex_data(const fm_mesh* mesh, const double* source,
                                              size_t source_count, size_t components, double* out,
                                              size_t capacity) {
  return transfer(mesh, source, source_count, components, out, capacity,
                  "fm_mesh_transfer_vertex_data");
}
FM_API fm_status fm_mesh_transfer_vertex_data_f(const fm_mesh* mesh, const float* source,
                                                size_t source_count, size_t components, float* out,
                                                size_t capacity) {
  return transfer(mesh, source, source_count, components, out, capacity,
                  "fm_mesh_transfer_vertex_data_f");
}

// ====================================================================== optimizer

namespace {

fm_problem& problem_ref(fm_problem* p, const char* fn) {
  require(p, fn, "problem");
  return *p;
}

void invalidate(fm_problem& p) {
  p.structure_dirty = true;
  p.optimizer.reset();
}

/// Checks vertex indices against the problem and returns them as ints.
std::vector<int> read_indices(const fm_problem& p, const std::uint32_t* data, std::size_t count,
                              const char* fn, const char* what) {
  if (count > 0) require(data, fn, what);
  std::vector<int> out(count);
  for (std::size_t i = 0; i < count; ++i) {
    if (data[i] >= static_cast<std::uint32_t>(p.problem.vertex_count))
      throw InvalidArgument(std::string(fn) + ": " + what + " " + str(i) + " references vertex " +
                            str(data[i]) + " (the problem has " + str(p.problem.vertex_count) +
                            " vertices)");
    out[i] = static_cast<int>(data[i]);
  }
  return out;
}

std::vector<double> read_weights(const double* weights, std::size_t count, double weight,
                                 const char* fn) {
  std::vector<double> out(count, weight);
  if (weights) std::copy(weights, weights + count, out.begin());
  for (std::size_t i = 0; i < count; ++i)
    if (!std::isfinite(out[i]) || out[i] < 0)
      throw InvalidArgument(std::string(fn) + ": weight " + str(i) + " is negative or not finite");
  return out;
}

fm_laplacian_options default_laplacian_options() {
  fm_laplacian_options o{};
  o.size = sizeof o;
  const LaplacianOptions d;
  o.weights = static_cast<int32_t>(d.weights);
  o.boundary = static_cast<int32_t>(d.boundary);
  o.cotangent_clamp = d.cotangent_clamp;
  o.clamp_negative = d.clamp_negative ? 1 : 0;
  return o;
}

fm_solver_options default_solver_options() {
  fm_solver_options o{};
  o.size = sizeof o;
  const SolverOptions d;
  o.backend = static_cast<int32_t>(d.backend);
  o.ordering = static_cast<int32_t>(d.ordering);
  o.threads = d.threads;
  o.auto_direct_limit = d.auto_direct_limit;
  o.cg_tolerance = d.cg_tolerance;
  o.cg_max_iterations = d.cg_max_iterations;
  o.compute_energies = d.compute_energies ? 1 : 0;
  return o;
}

fm_targets default_targets() {
  fm_targets t{};
  t.size = sizeof t;
  return t;
}

fm_precompute_report precompute_report(const fm_problem& p) {
  fm_precompute_report r{};
  r.size = sizeof r;
  r.factorizations = p.factorizations;
  r.refactorizations = p.refactorizations;
  if (p.optimizer && p.optimizer->precomputed()) {
    const PrecomputeReport& s = p.optimizer->precompute_report();
    r.backend = static_cast<int32_t>(s.backend);
    r.supernodal = s.supernodal ? 1 : 0;
    r.unknowns = s.unknowns;
    r.components = s.components;
    r.anchored_components = s.anchored_components;
    r.rows = s.rows;
    r.nnz_a = s.nnz_a;
    r.nnz_system = s.nnz_system;
    r.nnz_factor = s.nnz_factor;
    r.peak_memory_bytes = s.peak_memory_bytes;
    r.factor_flops = s.factor_flops;
    r.assembly_seconds = s.assembly_seconds;
    r.analysis_seconds = s.analysis_seconds;
    r.factorization_seconds = s.factorization_seconds;
  }
  return r;
}

void ensure_precomputed(fm_problem& p, const Progress& progress) {
  if (p.optimizer && !p.structure_dirty && !p.weights_dirty && p.optimizer->precomputed()) return;
  try {
    if (p.optimizer && !p.structure_dirty && p.optimizer->precomputed()) {
      p.optimizer->update_weights(p.problem, progress);
      ++p.refactorizations;
    } else {
      p.optimizer.reset();
      p.optimizer.emplace(p.problem, p.solver);
      p.optimizer->precompute(progress);
      ++p.factorizations;
    }
    progress.check();
  } catch (...) {
    // A failed or cancelled factorization leaves nothing half-built behind.
    p.optimizer.reset();
    p.structure_dirty = true;
    throw;
  }
  p.structure_dirty = false;
  p.weights_dirty = false;
}

Targets read_targets(const fm_problem& p, const fm_targets* in, const char* fn) {
  require(in, fn, "targets");
  const fm_targets t = read_struct(in, default_targets(), fn, "targets");
  const auto n = static_cast<std::size_t>(p.problem.vertex_count);
  if (t.vertex_count != n)
    throw InvalidArgument(std::string(fn) + ": targets.vertex_count is " + str(t.vertex_count) +
                          ", the problem has " + str(n) + " vertices");
  if (n > 0) require(t.reference, fn, "targets.reference");
  Targets out;
  out.reference = read_positions(t.reference, n, fn, "reference position");
  if (t.vertex_targets)
    out.vertex_targets =
        read_positions(t.vertex_targets, p.problem.vertices.size(), fn, "vertex target");
  if (t.pin_targets)
    out.pin_targets = read_positions(t.pin_targets, p.problem.pinned.size(), fn, "pin target");
  if (t.laplacian_targets)
    out.laplacian_targets = read_positions(t.laplacian_targets, n, fn, "Laplacian target");
  if (t.linear_targets)
    out.row_targets = read_positions(t.linear_targets, p.problem.rows.size(), fn, "linear target");
  return out;
}

fm_solve_report solve_report(const SolveResult& s) {
  fm_solve_report r{};
  r.size = sizeof r;
  r.residual = s.residual;
  r.iterations = s.iterations;
  r.converged = s.converged ? 1 : 0;
  auto fill = [](double* e, const Energies& x) {
    e[FM_TERM_LAPLACIAN] = x.laplacian;
    e[FM_TERM_VERTEX] = x.vertex;
    e[FM_TERM_FACE] = x.face;
    e[FM_TERM_EDGE] = x.edge;
    e[FM_TERM_RING] = x.ring;
    e[FM_TERM_LINEAR] = x.rows;
    e[FM_TERM_ANCHOR] = x.anchor;
  };
  fill(r.energy_before, s.energy_before);
  fill(r.energy_after, s.energy_after);
  r.rhs_seconds = s.rhs_seconds;
  r.solve_seconds = s.solve_seconds;
  return r;
}

}  // namespace

FM_API fm_status fm_laplacian_options_init(fm_laplacian_options* options, size_t struct_size) {
  return init_struct(options, struct_size, default_laplacian_options(),
                     "fm_laplacian_options_init");
}
FM_API fm_status fm_solver_options_init(fm_solver_options* options, size_t struct_size) {
  return init_struct(options, struct_size, default_solver_options(), "fm_solver_options_init");
}
FM_API fm_status fm_precompute_report_init(fm_precompute_report* report, size_t struct_size) {
  fm_precompute_report d{};
  d.size = sizeof d;
  return init_struct(report, struct_size, d, "fm_precompute_report_init");
}
FM_API fm_status fm_targets_init(fm_targets* targets, size_t struct_size) {
  return init_struct(targets, struct_size, default_targets(), "fm_targets_init");
}
FM_API fm_status fm_solve_report_init(fm_solve_report* report, size_t struct_size) {
  fm_solve_report d{};
  d.size = sizeof d;
  return init_struct(report, struct_size, d, "fm_solve_report_init");
}

FM_API fm_status fm_problem_create(size_t vertex_count, fm_problem** out) {
  return guard([&] {
    require(out, "fm_problem_create", "out");
    *out = nullptr;
    if (vertex_count > static_cast<std::size_t>(std::numeric_limits<int>::max()))
      throw InvalidArgument("fm_problem_create: " + str(vertex_count) +
                            " vertices exceed the supported 2^31 - 1");
    auto p = std::make_unique<fm_problem>();
    p->problem.vertex_count = static_cast<int>(vertex_count);
    *out = p.release();
  });
}

FM_API void fm_problem_destroy(fm_problem* problem) {
  delete problem;
}

FM_API fm_status fm_problem_set_laplacian(fm_problem* problem, const fm_mesh* mesh,
                                          const fm_laplacian_options* options) {
  return guard([&] {
    const char* fn = "fm_problem_set_laplacian";
    fm_problem& p = problem_ref(problem, fn);
    const fm_mesh& m = mesh_ref(mesh, fn);
    const fm_laplacian_options o = read_struct(options, default_laplacian_options(), fn, "options");
    if (m.vertex_count() != static_cast<std::size_t>(p.problem.vertex_count))
      throw InvalidArgument(std::string(fn) + ": the mesh has " + str(m.vertex_count()) +
                            " vertices, the problem " + str(p.problem.vertex_count));
    if (o.weights < FM_LAPLACIAN_UNIFORM || o.weights > FM_LAPLACIAN_MEAN_VALUE)
      throw InvalidArgument(std::string(fn) + ": unknown Laplacian weights " + str(o.weights));
    if (o.boundary != FM_BOUNDARY_ROWS_ONE_RING && o.boundary != FM_BOUNDARY_ROWS_CURVE)
      throw InvalidArgument(std::string(fn) + ": unknown boundary rows " + str(o.boundary));
    if (!(o.cotangent_clamp > 0))
      throw InvalidArgument(std::string(fn) + ": cotangent_clamp must be positive");
    SparseMatrix L;
    if (o.weights == FM_LAPLACIAN_UNIFORM && o.boundary == FM_BOUNDARY_ROWS_ONE_RING &&
        !m.triangulated()) {
      L = uniform_laplacian(p.problem.vertex_count, polygon_edges(m));
    } else {
      LaplacianOptions lo;
      lo.weights = static_cast<LaplacianWeights>(o.weights);
      lo.boundary = static_cast<BoundaryRows>(o.boundary);
      lo.cotangent_clamp = o.cotangent_clamp;
      lo.clamp_negative = o.clamp_negative != 0;
      L = laplacian(m.V, triangulate(m), lo);
    }
    p.problem.laplacian = std::move(L);
    invalidate(p);
  });
}

FM_API fm_status fm_problem_clear_laplacian(fm_problem* problem) {
  return guard([&] {
    fm_problem& p = problem_ref(problem, "fm_problem_clear_laplacian");
    p.problem.laplacian = SparseMatrix();
    p.problem.rings.clear();
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_vertex_constraints(fm_problem* problem, const uint32_t* vertices,
                                                   size_t count, const double* weights,
                                                   double weight) {
  return guard([&] {
    const char* fn = "fm_problem_add_vertex_constraints";
    fm_problem& p = problem_ref(problem, fn);
    const auto v = read_indices(p, vertices, count, fn, "vertex");
    const auto w = read_weights(weights, count, weight, fn);
    for (std::size_t i = 0; i < count; ++i) p.problem.vertices.push_back({v[i], w[i]});
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_face_constraints(fm_problem* problem, const uint32_t* triangles,
                                                 size_t count, const double* weights,
                                                 double weight) {
  return guard([&] {
    const char* fn = "fm_problem_add_face_constraints";
    fm_problem& p = problem_ref(problem, fn);
    const auto v = read_indices(p, triangles, 3 * count, fn, "triangle corner");
    const auto w = read_weights(weights, count, weight, fn);
    for (std::size_t i = 0; i < count; ++i)
      p.problem.faces.push_back({{v[3 * i], v[3 * i + 1], v[3 * i + 2]}, w[i]});
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_mesh_face_constraints(fm_problem* problem, const fm_mesh* mesh,
                                                      double weight) {
  return guard([&] {
    const char* fn = "fm_problem_add_mesh_face_constraints";
    fm_problem& p = problem_ref(problem, fn);
    const fm_mesh& m = mesh_ref(mesh, fn);
    if (m.vertex_count() != static_cast<std::size_t>(p.problem.vertex_count))
      throw InvalidArgument(std::string(fn) + ": the mesh has " + str(m.vertex_count()) +
                            " vertices, the problem " + str(p.problem.vertex_count));
    read_weights(&weight, 1, weight, fn);
    add_face_constraints(p.problem, triangulate(m), weight);
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_edge_constraints(fm_problem* problem, const uint32_t* edges,
                                                 size_t count, const double* weights,
                                                 double weight) {
  return guard([&] {
    const char* fn = "fm_problem_add_edge_constraints";
    fm_problem& p = problem_ref(problem, fn);
    const auto v = read_indices(p, edges, 2 * count, fn, "edge end");
    const auto w = read_weights(weights, count, weight, fn);
    for (std::size_t i = 0; i < count; ++i)
      p.problem.edges.push_back({{v[2 * i], v[2 * i + 1]}, w[i]});
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_ring_constraints(fm_problem* problem, const uint32_t* vertices,
                                                 size_t count, const double* weights,
                                                 double weight) {
  return guard([&] {
    const char* fn = "fm_problem_add_ring_constraints";
    fm_problem& p = problem_ref(problem, fn);
    if (p.problem.laplacian.rows() == 0 && count > 0)
      throw InvalidArgument(std::string(fn) + ": set a Laplacian first (it defines the one-rings)");
    const auto v = read_indices(p, vertices, count, fn, "vertex");
    const auto w = read_weights(weights, count, weight, fn);
    for (std::size_t i = 0; i < count; ++i) p.problem.rings.push_back({v[i], w[i]});
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_linear_constraint(fm_problem* problem, const uint32_t* vertices,
                                                  const double* coefficients, size_t term_count,
                                                  double weight, const double* target,
                                                  int relative) {
  return guard([&] {
    const char* fn = "fm_problem_add_linear_constraint";
    fm_problem& p = problem_ref(problem, fn);
    if (term_count == 0) throw InvalidArgument(std::string(fn) + ": a row needs terms");
    const auto v = read_indices(p, vertices, term_count, fn, "term");
    require(coefficients, fn, "coefficients");
    read_weights(&weight, 1, weight, fn);
    LinearConstraint row;
    row.weight = weight;
    row.relative = relative != 0;
    for (std::size_t i = 0; i < term_count; ++i) {
      if (!std::isfinite(coefficients[i]))
        throw InvalidArgument(std::string(fn) + ": coefficient " + str(i) + " is not finite");
      row.terms.emplace_back(v[i], coefficients[i]);
    }
    if (target) {
      for (int k = 0; k < 3; ++k)
        if (!std::isfinite(target[k]))
          throw InvalidArgument(std::string(fn) + ": the target is not finite");
      row.target << target[0], target[1], target[2];
    }
    p.problem.rows.push_back(std::move(row));
    invalidate(p);
  });
}

FM_API fm_status fm_problem_add_pins(fm_problem* problem, const uint32_t* vertices, size_t count) {
  return guard([&] {
    const char* fn = "fm_problem_add_pins";
    fm_problem& p = problem_ref(problem, fn);
    const auto v = read_indices(p, vertices, count, fn, "pin");
    std::vector<char> pinned(static_cast<std::size_t>(p.problem.vertex_count), 0);
    for (int q : p.problem.pinned) pinned[static_cast<std::size_t>(q)] = 1;
    for (std::size_t i = 0; i < count; ++i)
      if (pinned[static_cast<std::size_t>(v[i])]++)
        throw InvalidArgument(std::string(fn) + ": vertex " + str(static_cast<std::size_t>(v[i])) +
                              " is pinned twice");
    p.problem.pinned.insert(p.problem.pinned.end(), v.begin(), v.end());
    invalidate(p);
  });
}

FM_API fm_status fm_problem_clear_pins(fm_problem* problem) {
  return guard([&] {
    fm_problem& p = problem_ref(problem, "fm_problem_clear_pins");
    p.problem.pinned.clear();
    invalidate(p);
  });
}

FM_API fm_status fm_problem_clear_constraints(fm_problem* problem) {
  return guard([&] {
    fm_problem& p = problem_ref(problem, "fm_problem_clear_constraints");
    p.problem.vertices.clear();
    p.problem.faces.clear();
    p.problem.edges.clear();
    p.problem.rings.clear();
    p.problem.rows.clear();
    invalidate(p);
  });
}

FM_API fm_status fm_problem_set_laplacian_weights(fm_problem* problem, const double* weights,
                                                  size_t count) {
  return guard([&] {
    const char* fn = "fm_problem_set_laplacian_weights";
    fm_problem& p = problem_ref(problem, fn);
    if (weights == nullptr) {
      p.problem.laplacian_weights.resize(0);
    } else {
      if (count != static_cast<std::size_t>(p.problem.vertex_count))
        throw InvalidArgument(std::string(fn) + ": " + str(count) + " weights for " +
                              str(p.problem.vertex_count) + " vertices");
      const auto w = read_weights(weights, count, 1.0, fn);
      p.problem.laplacian_weights =
          Eigen::Map<const Eigen::VectorXd>(w.data(), static_cast<Eigen::Index>(count));
    }
    invalidate(p);
  });
}

FM_API fm_status fm_problem_set_weights(fm_problem* problem, fm_term term, const double* weights,
                                        size_t count) {
  return guard([&] {
    const char* fn = "fm_problem_set_weights";
    fm_problem& p = problem_ref(problem, fn);
    require(weights, fn, "weights");
    auto expect = [&](std::size_t n, const char* what) {
      if (count != n)
        throw InvalidArgument(std::string(fn) + ": " + str(count) + " weights for " + str(n) + " " +
                              what);
    };
    const auto w = read_weights(weights, count, 1.0, fn);
    switch (term) {
      case FM_TERM_LAPLACIAN:
        expect(static_cast<std::size_t>(p.problem.vertex_count), "Laplacian rows");
        p.problem.laplacian_weights =
            Eigen::Map<const Eigen::VectorXd>(w.data(), static_cast<Eigen::Index>(count));
        break;
      case FM_TERM_VERTEX:
        expect(p.problem.vertices.size(), "vertex constraints");
        for (std::size_t i = 0; i < count; ++i) p.problem.vertices[i].weight = w[i];
        break;
      case FM_TERM_FACE:
        expect(p.problem.faces.size(), "face constraints");
        for (std::size_t i = 0; i < count; ++i) p.problem.faces[i].weight = w[i];
        break;
      case FM_TERM_EDGE:
        expect(p.problem.edges.size(), "edge constraints");
        for (std::size_t i = 0; i < count; ++i) p.problem.edges[i].weight = w[i];
        break;
      case FM_TERM_RING:
        expect(p.problem.rings.size(), "ring constraints");
        for (std::size_t i = 0; i < count; ++i) p.problem.rings[i].weight = w[i];
        break;
      case FM_TERM_LINEAR:
        expect(p.problem.rows.size(), "linear constraints");
        for (std::size_t i = 0; i < count; ++i) p.problem.rows[i].weight = w[i];
        break;
      default:
        throw InvalidArgument(std::string(fn) + ": term " + str(static_cast<std::size_t>(term)) +
                              " has no settable weights");
    }
    p.weights_dirty = true;
  });
}

FM_API fm_status fm_problem_set_free_components(fm_problem* problem, fm_free_components mode,
                                                double anchor_weight) {
  return guard([&] {
    const char* fn = "fm_problem_set_free_components";
    fm_problem& p = problem_ref(problem, fn);
    if (mode != FM_FREE_COMPONENTS_ERROR && mode != FM_FREE_COMPONENTS_ANCHOR)
      throw InvalidArgument(std::string(fn) + ": unknown mode " + str(mode));
    if (!(anchor_weight > 0) || !std::isfinite(anchor_weight))
      throw InvalidArgument(std::string(fn) + ": anchor_weight must be positive and finite");
    p.problem.free_components =
        mode == FM_FREE_COMPONENTS_ANCHOR ? FreeComponents::anchor : FreeComponents::error;
    p.problem.anchor_weight = anchor_weight;
    invalidate(p);
  });
}

namespace fairmesh::capi {
SolverOptions read_solver_options(const fm_solver_options* options, const char* fn) {
  const fm_solver_options o = read_struct(options, default_solver_options(), fn, "solver options");
  if (o.backend < FM_SOLVER_AUTOMATIC || o.backend > FM_SOLVER_CONJUGATE_GRADIENT)
    throw InvalidArgument(std::string(fn) + ": unknown solver backend " + str(o.backend));
  if (o.ordering < FM_ORDERING_METIS || o.ordering > FM_ORDERING_AUTOMATIC)
    throw InvalidArgument(std::string(fn) + ": unknown ordering " + str(o.ordering));
  if (o.threads < 0) throw InvalidArgument(std::string(fn) + ": threads is negative");
  if (o.auto_direct_limit < 0)
    throw InvalidArgument(std::string(fn) + ": auto_direct_limit is negative");
  if (!(o.cg_tolerance > 0) || !std::isfinite(o.cg_tolerance))
    throw InvalidArgument(std::string(fn) + ": cg_tolerance must be positive");
  if (o.cg_max_iterations < 1)
    throw InvalidArgument(std::string(fn) + ": cg_max_iterations must be at least 1");
  SolverOptions s;
  s.backend = static_cast<SolverBackend>(o.backend);
  s.ordering = static_cast<Ordering>(o.ordering);
  s.threads = o.threads;
  s.auto_direct_limit = o.auto_direct_limit;
  s.cg_tolerance = o.cg_tolerance;
  s.cg_max_iterations = o.cg_max_iterations;
  s.compute_energies = o.compute_energies != 0;
  return s;
}
}  // namespace fairmesh::capi

FM_API fm_status fm_problem_set_solver_options(fm_problem* problem,
                                               const fm_solver_options* options) {
  return guard([&] {
    const char* fn = "fm_problem_set_solver_options";
    fm_problem& p = problem_ref(problem, fn);
    p.solver = read_solver_options(options, fn);
    invalidate(p);
  });
}

FM_API fm_status fm_problem_precompute(fm_problem* problem, fm_progress_fn progress,
                                       void* user_data, fm_precompute_report* report) {
  return guard([&] {
    const char* fn = "fm_problem_precompute";
    fm_problem& p = problem_ref(problem, fn);
    if (report) check_struct(report, fn, "report");
    ensure_precomputed(p, make_progress(progress, user_data));
    write_struct(report, precompute_report(p), fn, "report");
  });
}

FM_API fm_status fm_problem_get_precompute_report(const fm_problem* problem,
                                                  fm_precompute_report* report) {
  return guard([&] {
    const char* fn = "fm_problem_get_precompute_report";
    require(problem, fn, "problem");
    require(report, fn, "report");
    write_struct(report, precompute_report(*problem), fn, "report");
  });
}

FM_API fm_status fm_problem_solve(fm_problem* problem, const fm_targets* targets, double* out,
                                  size_t vertex_capacity, fm_progress_fn progress, void* user_data,
                                  fm_solve_report* report) {
  return fm_problem_solve_batch(problem, targets, 1, out, vertex_capacity, progress, user_data,
                                report);
}

FM_API fm_status fm_problem_solve_batch(fm_problem* problem, const fm_targets* targets,
                                        size_t count, double* out, size_t vertex_capacity,
                                        fm_progress_fn progress, void* user_data,
                                        fm_solve_report* reports) {
  return guard([&] {
    const char* fn = count == 1 ? "fm_problem_solve" : "fm_problem_solve_batch";
    fm_problem& p = problem_ref(problem, fn);
    require(targets, fn, "targets");
    require(out, fn, "out");
    if (count == 0) throw InvalidArgument(std::string(fn) + ": count is 0");
    const auto n = static_cast<std::size_t>(p.problem.vertex_count);
    check_capacity(vertex_capacity, n, fn, "out");
    // The caller's struct sizes give the array strides (older headers: smaller).
    const std::size_t target_stride = targets->size;
    check_struct(targets, fn, "targets");
    std::size_t report_stride = 0;
    if (reports) {
      check_struct(reports, fn, "report");
      report_stride = reports->size;
    }
    std::vector<Targets> sets;
    sets.reserve(count);
    for (std::size_t k = 0; k < count; ++k) {
      const auto* t = reinterpret_cast<const fm_targets*>(
          reinterpret_cast<const unsigned char*>(targets) + k * target_stride);
      if (t->size != target_stride)
        throw InvalidArgument(std::string(fn) + ": targets[" + str(k) +
                              "] has a different size than targets[0]");
      sets.push_back(read_targets(p, t, fn));
    }
    const Progress pr = make_progress(progress, user_data);
    ensure_precomputed(p, pr);
    std::vector<SolveResult> results = p.optimizer->solve(sets, pr);
    pr.check();
    for (std::size_t k = 0; k < count; ++k)
      write_positions(results[k].positions, out + k * vertex_capacity * 3, vertex_capacity, fn,
                      "out");
    if (reports)
      for (std::size_t k = 0; k < count; ++k) {
        auto* r = reinterpret_cast<fm_solve_report*>(reinterpret_cast<unsigned char*>(reports) +
                                                     k * report_stride);
        write_struct(r, solve_report(results[k]), fn, "report");
      }
  });
}
