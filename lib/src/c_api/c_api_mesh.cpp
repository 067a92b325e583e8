// The C API's fm_mesh handle: creation, attributes, shapes, locks, origins (fairmesh.h).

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
      const Eigen::Vector3d sum = detail::newell_normal(m.face_sizes[f], [&](std::uint32_t k) {
        return Eigen::Vector3d(m.V.row(m.indices[offsets[f] + k]).transpose());
      });
      face_normal[f] = 0.5 * sum.transpose();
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
