#include "geometry/mesh_topology.hpp"

#include <algorithm>
#include <numeric>

#include "core/parallel.hpp"

namespace fairmesh::detail {

int Topology::find_edge(int a, int b) const {
  if (a > b) std::swap(a, b);
  const std::array<int, 2> key{a, b};
  auto it = std::lower_bound(edges.begin(), edges.end(), key);
  if (it == edges.end() || *it != key) return -1;
  return static_cast<int>(it - edges.begin());
}

VertexFaces build_vertex_faces(int vertex_count, const Triangles& F) {
  VertexFaces vf;
  const auto nf = static_cast<std::size_t>(F.rows());
  vf.begin.assign(static_cast<std::size_t>(vertex_count) + 1, 0);
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = F(static_cast<Eigen::Index>(f), k);
      // a face with a repeated corner is listed once per distinct vertex
      bool repeated = false;
      for (int q = 0; q < k; ++q) repeated |= F(static_cast<Eigen::Index>(f), q) == v;
      if (!repeated) ++vf.begin[static_cast<std::size_t>(v) + 1];
    }
  std::partial_sum(vf.begin.begin(), vf.begin.end(), vf.begin.begin());
  vf.faces.resize(static_cast<std::size_t>(vf.begin.back()));
  std::vector<int> fill(vf.begin.begin(), vf.begin.end() - 1);
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int v = F(static_cast<Eigen::Index>(f), k);
      bool repeated = false;
      for (int q = 0; q < k; ++q) repeated |= F(static_cast<Eigen::Index>(f), q) == v;
      if (!repeated)
        vf.faces[static_cast<std::size_t>(fill[static_cast<std::size_t>(v)]++)] =
            static_cast<int>(f);
    }
  return vf;
}

Topology build_topology(int vertex_count, const Triangles& F) {
  Topology t;
  t.vertex_count = vertex_count;
  t.face_count = static_cast<int>(F.rows());
  const std::size_t nf = static_cast<std::size_t>(F.rows());
  const std::size_t nh = 3 * nf;
  // Counting sort of the half-edges by their smaller vertex, then a small sort
  // per bucket by (larger vertex, half-edge): edges come out sorted (a, b)
  // without a global comparison sort.
  std::vector<int> bucket(static_cast<std::size_t>(vertex_count) + 1, 0);
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(static_cast<Eigen::Index>(f), k),
                b = F(static_cast<Eigen::Index>(f), (k + 1) % 3);
      if (a != b) ++bucket[static_cast<std::size_t>(std::min(a, b)) + 1];
    }
  std::partial_sum(bucket.begin(), bucket.end(), bucket.begin());
  struct Half {
    int other;
    int h;
  };
  std::vector<Half> halves(static_cast<std::size_t>(bucket.back()));
  {
    std::vector<int> fill(bucket.begin(), bucket.end() - 1);
    for (std::size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) {
        const int a = F(static_cast<Eigen::Index>(f), k),
                  b = F(static_cast<Eigen::Index>(f), (k + 1) % 3);
        if (a == b) continue;
        halves[static_cast<std::size_t>(fill[static_cast<std::size_t>(std::min(a, b))]++)] = {
            std::max(a, b), static_cast<int>(3 * f) + k};
      }
  }
  t.face_edges.assign(nh, -1);
  t.edge_faces.reserve(nh);
  t.edge_face_begin.reserve(nh / 2 + 2);
  for (int a = 0; a < vertex_count; ++a) {
    Half* first = halves.data() + bucket[static_cast<std::size_t>(a)];
    Half* last = halves.data() + bucket[static_cast<std::size_t>(a) + 1];
    // insertion sort: buckets hold about three half-edges
    for (Half* i = first + 1; i < last; ++i) {
      const Half x = *i;
      Half* j = i;
      while (j > first &&
             ((j - 1)->other > x.other || ((j - 1)->other == x.other && (j - 1)->h > x.h))) {
        *j = *(j - 1);
        --j;
      }
      *j = x;
    }
    for (Half* i = first; i < last;) {
      const int b = i->other;
      const int e = static_cast<int>(t.edges.size());
      t.edges.push_back({a, b});
      t.edge_face_begin.push_back(static_cast<int>(t.edge_faces.size()));
      for (; i < last && i->other == b; ++i) {
        t.face_edges[static_cast<std::size_t>(i->h)] = e;
        const int f = i->h / 3;
        if (t.edge_faces.size() == static_cast<std::size_t>(t.edge_face_begin.back()) ||
            t.edge_faces.back() != f)
          t.edge_faces.push_back(f);
      }
    }
  }
  t.edge_face_begin.push_back(static_cast<int>(t.edge_faces.size()));

  VertexFaces vf = build_vertex_faces(vertex_count, F);
  t.vertex_face_begin = std::move(vf.begin);
  t.vertex_faces = std::move(vf.faces);
  return t;
}

void face_vertex_rings(const Topology& topo, const Triangles& F, std::vector<int>& ring_begin,
                       std::vector<int>& ring) {
  const int nf = static_cast<int>(F.rows());
  std::vector<int> count(static_cast<std::size_t>(nf) + 1, 0);
  std::vector<std::vector<int>> local;
  // Two passes (count, fill) keep the result deterministic and allocation-light.
  auto gather = [&](int f, std::vector<int>& out) {
    out.clear();
    for (int k = 0; k < 3; ++k) {
      const int v = F(f, k);
      for (int q = topo.vertex_face_begin[static_cast<std::size_t>(v)];
           q < topo.vertex_face_begin[static_cast<std::size_t>(v) + 1]; ++q)
        out.push_back(topo.vertex_faces[static_cast<std::size_t>(q)]);
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  };
#pragma omp parallel if (nf > parallel_threshold)
  {
    std::vector<int> buf;
#pragma omp for schedule(static)
    for (int f = 0; f < nf; ++f) {
      gather(f, buf);
      count[static_cast<std::size_t>(f) + 1] = static_cast<int>(buf.size());
    }
  }
  std::partial_sum(count.begin(), count.end(), count.begin());
  ring_begin = count;
  ring.resize(static_cast<std::size_t>(count.back()));
#pragma omp parallel if (nf > parallel_threshold)
  {
    std::vector<int> buf;
#pragma omp for schedule(static)
    for (int f = 0; f < nf; ++f) {
      gather(f, buf);
      std::copy(buf.begin(), buf.end(), ring.begin() + ring_begin[static_cast<std::size_t>(f)]);
    }
  }
}

void face_normals_areas(const Positions& V, const Triangles& F, Positions& N,
                        Eigen::VectorXd& area) {
  const Eigen::Index nf = F.rows();
  N.resize(nf, 3);
  area.resize(nf);
#pragma omp parallel for schedule(static) if (nf > parallel_threshold)
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Eigen::RowVector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::RowVector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    area(f) = 0.5 * len;
    if (len > 0.0 && std::isfinite(len))
      N.row(f) = n / len;
    else
      N.row(f).setZero();
  }
}

double mean_edge_length(const Positions& V, const Topology& topo) {
  if (topo.edges.empty()) return 0.0;
  double sum = 0.0;
  for (const auto& e : topo.edges) sum += (V.row(e[0]) - V.row(e[1])).norm();
  return sum / static_cast<double>(topo.edges.size());
}

}  // namespace fairmesh::detail
