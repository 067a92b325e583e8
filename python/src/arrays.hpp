#pragma once
// numpy arrays <-> the library's types. Inputs are checked (shape, dtype kind, finite values,
// index ranges) and raise fairmesh.InvalidArgument naming the argument; outputs hand their
// buffer to numpy without a copy (the array owns the moved C++ storage through a capsule).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <vector>

#include "fairmesh/core/mesh.hpp"

namespace fairmesh::python {

namespace py = pybind11;

/// Faces as the scene model stores them: corner counts and concatenated corners.
struct Faces {
  std::vector<std::uint32_t> sizes;
  std::vector<std::uint32_t> indices;
  [[nodiscard]] bool triangles() const;
};

/// An (n, 3) array of real numbers as vertex-major doubles (a POSITION stream). Throws
/// InvalidArgument "`what` must be ..." for another shape or a non-finite value.
std::vector<double> read_points(const py::handle& array, const char* what);
/// The same as an Eigen matrix (#V by 3).
Positions read_positions(const py::handle& array, const char* what);
/// (m, k) integer array or a sequence of index sequences (polygons of 3 or more corners),
/// every index in [0, vertex_count).
Faces read_faces(const py::handle& faces, std::size_t vertex_count, const char* what);
/// An (m, 3) integer array of triangles, every index in [0, vertex_count).
Triangles read_triangles(const py::handle& faces, std::size_t vertex_count, const char* what);
/// A 1-D sequence of vertex indices in [0, vertex_count).
std::vector<int> read_vertex_list(const py::handle& list, std::size_t vertex_count,
                                  const char* what);
/// An (m, k) integer array with every index in [0, vertex_count).
Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> read_index_rows(
    const py::handle& array, int k, std::size_t vertex_count, const char* what);

/// Vertex-major values with `columns` per row as an (n, columns) float64 array (no copy).
py::array_t<double> points_array(std::vector<double>&& values, int columns = 3);
/// A #V by 3 matrix as an (n, 3) float64 array (no copy; Fortran order).
py::array_t<double> positions_array(Positions&& V);
/// Faces as an (m, k) int32 array when every face has k corners, else a list of int32 arrays.
py::object faces_object(const std::vector<std::uint32_t>& sizes,
                        std::vector<std::uint32_t>&& indices);
/// A vector as a 1-D array (no copy).
template <class T>
py::array_t<T> vector_array(std::vector<T>&& values) {
  auto* owned = new std::vector<T>(std::move(values));
  py::capsule free(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>({static_cast<py::ssize_t>(owned->size())}, owned->data(), free);
}

}  // namespace fairmesh::python
