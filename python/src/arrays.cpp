// Checked conversions of numpy arrays and zero-copy results.

#include "arrays.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "fairmesh/core/error.hpp"

namespace fairmesh::python {

namespace {

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

/// `object` as a C-contiguous float64 array (converted only when it is not one already).
py::array_t<double, py::array::c_style> as_doubles(const py::handle& object, const char* what) {
  const py::array a = py::array::ensure(object);
  if (!a || !(a.dtype().kind() == 'f' || a.dtype().kind() == 'i' || a.dtype().kind() == 'u'))
    throw InvalidArgument(std::string(what) + " must be an array of real numbers");
  return py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
}

/// `object` as a C-contiguous int64 array; refuses floating-point and boolean arrays.
py::array_t<std::int64_t, py::array::c_style> as_indices(const py::handle& object,
                                                         const char* what) {
  const py::array a = py::array::ensure(object);
  if (!a || !(a.dtype().kind() == 'i' || a.dtype().kind() == 'u'))
    throw InvalidArgument(std::string(what) + " must be an array of integer vertex indices");
  return py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
}

void check_index(std::int64_t v, std::size_t vertex_count, const char* what, std::size_t where) {
  if (v < 0 || static_cast<std::uint64_t>(v) >= vertex_count)
    throw InvalidArgument(std::string(what) + ": index " + std::to_string(v) + " at entry " +
                          std::to_string(where) + " is not a vertex (there are " +
                          std::to_string(vertex_count) + ")");
}

Faces faces_from_array(const py::array_t<std::int64_t, py::array::c_style>& a,
                       std::size_t vertex_count, const char* what) {
  if (a.ndim() != 2 || a.shape(1) < 3)
    throw InvalidArgument(std::string(what) + " must have shape (m, k) with k >= 3, got " +
                          shape_text(a));
  Faces f;
  const auto k = static_cast<std::size_t>(a.shape(1));
  f.sizes.assign(static_cast<std::size_t>(a.shape(0)), static_cast<std::uint32_t>(k));
  f.indices.resize(static_cast<std::size_t>(a.size()));
  const std::int64_t* d = a.data();
  for (std::size_t i = 0; i < f.indices.size(); ++i) {
    check_index(d[i], vertex_count, what, i / k);
    f.indices[i] = static_cast<std::uint32_t>(d[i]);
  }
  return f;
}

Faces faces_from_lists(const py::sequence& faces, std::size_t vertex_count, const char* what) {
  Faces f;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const auto face = as_indices(faces[i], what);
    if (face.ndim() != 1 || face.size() < 3)
      throw InvalidArgument(std::string(what) + ": face " + std::to_string(i) +
                            " must list 3 or more vertex indices");
    for (py::ssize_t c = 0; c < face.size(); ++c) {
      check_index(face.data()[c], vertex_count, what, i);
      f.indices.push_back(static_cast<std::uint32_t>(face.data()[c]));
    }
    f.sizes.push_back(static_cast<std::uint32_t>(face.size()));
  }
  return f;
}

}  // namespace

bool Faces::triangles() const {
  for (std::uint32_t s : sizes)
    if (s != 3) return false;
  return true;
}

std::vector<double> read_points(const py::handle& array, const char* what) {
  const auto a = as_doubles(array, what);
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw InvalidArgument(std::string(what) + " must have shape (n, 3), got " + shape_text(a));
  std::vector<double> out(a.data(), a.data() + a.size());
  for (std::size_t i = 0; i < out.size(); ++i)
    if (!std::isfinite(out[i]))
      throw InvalidArgument(std::string(what) + ": vertex " + std::to_string(i / 3) +
                            " is not finite");
  return out;
}

Positions read_positions(const py::handle& array, const char* what) {
  const std::vector<double> v = read_points(array, what);
  Positions V(static_cast<Eigen::Index>(v.size() / 3), 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (int c = 0; c < 3; ++c) V(i, c) = v[static_cast<std::size_t>(i * 3 + c)];
  return V;
}

Faces read_faces(const py::handle& faces, std::size_t vertex_count, const char* what) {
  if (py::isinstance<py::array>(faces))
    return faces_from_array(as_indices(faces, what), vertex_count, what);
  if (!py::isinstance<py::sequence>(faces) || py::isinstance<py::str>(faces))
    throw InvalidArgument(std::string(what) +
                          " must be an (m, k) integer array or a list of index lists");
  return faces_from_lists(py::reinterpret_borrow<py::sequence>(faces), vertex_count, what);
}

Triangles read_triangles(const py::handle& faces, std::size_t vertex_count, const char* what) {
  const auto rows = read_index_rows(faces, 3, vertex_count, what);
  return rows;
}

std::vector<int> read_vertex_list(const py::handle& list, std::size_t vertex_count,
                                  const char* what) {
  const auto a = as_indices(list, what);
  if (a.ndim() != 1)
    throw InvalidArgument(std::string(what) + " must be a 1-D list of vertex indices, got shape " +
                          shape_text(a));
  std::vector<int> out(static_cast<std::size_t>(a.size()));
  for (std::size_t i = 0; i < out.size(); ++i) {
    check_index(a.data()[i], vertex_count, what, i);
    out[i] = static_cast<int>(a.data()[i]);
  }
  return out;
}

Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> read_index_rows(
    const py::handle& array, int k, std::size_t vertex_count, const char* what) {
  const auto a = as_indices(array, what);
  if (a.ndim() != 2 || a.shape(1) != k)
    throw InvalidArgument(std::string(what) + " must have shape (m, " + std::to_string(k) +
                          "), got " + shape_text(a));
  Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> out(a.shape(0), k);
  for (py::ssize_t i = 0; i < a.size(); ++i) {
    check_index(a.data()[i], vertex_count, what, static_cast<std::size_t>(i / k));
    out.data()[i] = static_cast<int>(a.data()[i]);
  }
  return out;
}

py::array_t<double> points_array(std::vector<double>&& values, int columns) {
  auto* owned = new std::vector<double>(std::move(values));
  py::capsule free(owned, [](void* p) { delete static_cast<std::vector<double>*>(p); });
  const auto rows = static_cast<py::ssize_t>(owned->size() / static_cast<std::size_t>(columns));
  return py::array_t<double>({rows, static_cast<py::ssize_t>(columns)}, owned->data(), free);
}

py::array_t<double> positions_array(Positions&& V) {
  auto* owned = new Positions(std::move(V));
  py::capsule free(owned, [](void* p) { delete static_cast<Positions*>(p); });
  const auto rows = static_cast<py::ssize_t>(owned->rows());
  const auto d = static_cast<py::ssize_t>(sizeof(double));
  return py::array_t<double>({rows, py::ssize_t{3}}, {d, d * std::max<py::ssize_t>(rows, 1)},
                             owned->data(), free);
}

py::object faces_object(const std::vector<std::uint32_t>& sizes,
                        std::vector<std::uint32_t>&& indices) {
  for (std::uint32_t v : indices)
    if (v > static_cast<std::uint32_t>(std::numeric_limits<std::int32_t>::max()))
      throw ProcessingError("a vertex index does not fit a 32-bit signed integer");
  const bool uniform =
      std::all_of(sizes.begin(), sizes.end(), [&](std::uint32_t s) { return s == sizes.front(); });
  // int32 and uint32 share their bits below 2^31: the array reads the moved buffer as int32.
  auto* owned = new std::vector<std::uint32_t>(std::move(indices));
  py::capsule free(owned, [](void* p) { delete static_cast<std::vector<std::uint32_t>*>(p); });
  const auto* data = reinterpret_cast<const std::int32_t*>(owned->data());
  if (uniform) {
    const py::ssize_t k = sizes.empty() ? 3 : sizes.front();
    const auto m = static_cast<py::ssize_t>(owned->size()) / k;
    return py::array_t<std::int32_t>({m, k}, data, free);
  }
  py::list out;
  std::size_t at = 0;
  for (std::uint32_t s : sizes) {
    out.append(py::array_t<std::int32_t>({static_cast<py::ssize_t>(s)}, data + at, free));
    at += s;
  }
  return out;
}

}  // namespace fairmesh::python
