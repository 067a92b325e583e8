// Partitioning and scattering the mesh (local_mesh.hpp).

#include "local_mesh.hpp"

#include <petscmat.h>

#include <algorithm>
#include <numeric>

#include "fairmesh/core/error.hpp"

namespace fairmesh::mpi {

namespace {

/// Rank r's block of n items in the initial (contiguous) distribution.
std::array<int, 2> block(int n, int size, int r) {
  const int q = n / size, rem = n % size;
  const int b = r * q + std::min(r, rem);
  return {b, b + q + (r < rem ? 1 : 0)};
}

/// The vertex graph of F (no self loops, each neighbour once) as CSR.
void vertex_graph(int n, const Triangles& F, std::vector<int>& xadj, std::vector<int>& adj) {
  std::vector<std::vector<int>> nb(static_cast<std::size_t>(n));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a == b) continue;
      nb[static_cast<std::size_t>(a)].push_back(b);
      nb[static_cast<std::size_t>(b)].push_back(a);
    }
  xadj.assign(static_cast<std::size_t>(n) + 1, 0);
  adj.clear();
  for (int v = 0; v < n; ++v) {
    auto& l = nb[static_cast<std::size_t>(v)];
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
    adj.insert(adj.end(), l.begin(), l.end());
    xadj[static_cast<std::size_t>(v) + 1] = static_cast<int>(adj.size());
    std::vector<int>().swap(l);
  }
}

std::string choose_partitioner(const std::string& asked) {
  if (asked != "auto") return asked;
#if defined(PETSC_HAVE_PARMETIS)
  return MATPARTITIONINGPARMETIS;
#elif defined(PETSC_HAVE_PTSCOTCH)
  return MATPARTITIONINGPTSCOTCH;
#else
  return MATPARTITIONINGCURRENT;
#endif
}

/// Each rank's block of the graph in a MATMPIADJ, partitioned into one part per
/// rank. Returns this block's part and distributed index of each vertex.
void partition_block(const Session& s, int n, const std::vector<int>& xadj,
                     const std::vector<int>& adj, const std::string& type, std::vector<int>& part,
                     std::vector<int>& number) {
  const auto [b, e] = block(n, s.size(), s.rank());
  const int m = e - b;
  // the block's CSR from rank 0
  std::vector<int> counts(static_cast<std::size_t>(s.size())), displs(counts.size());
  std::vector<int> rows(static_cast<std::size_t>(m) + 1);
  std::vector<int> xcounts(counts.size()), xdispls(counts.size());
  for (int r = 0; r < s.size(); ++r) {
    const auto [rb, re] = block(n, s.size(), r);
    xcounts[static_cast<std::size_t>(r)] = re - rb + 1;
    xdispls[static_cast<std::size_t>(r)] = rb;
    if (s.root()) {
      displs[static_cast<std::size_t>(r)] = xadj[static_cast<std::size_t>(rb)];
      counts[static_cast<std::size_t>(r)] =
          xadj[static_cast<std::size_t>(re)] - xadj[static_cast<std::size_t>(rb)];
    }
  }
  MPI_Scatterv(xadj.data(), xcounts.data(), xdispls.data(), MPI_INT, rows.data(), m + 1, MPI_INT, 0,
               s.comm());
  const int nnz = rows.back() - rows.front();
  PetscInt *ia = nullptr, *ja = nullptr;
  check_petsc(PetscMalloc1(m + 1, &ia), "PetscMalloc");
  check_petsc(PetscMalloc1(std::max(nnz, 1), &ja), "PetscMalloc");
  std::vector<int> cols(static_cast<std::size_t>(nnz));
  MPI_Scatterv(adj.data(), counts.data(), displs.data(), MPI_INT, cols.data(), nnz, MPI_INT, 0,
               s.comm());
  for (int i = 0; i <= m; ++i) ia[i] = rows[static_cast<std::size_t>(i)] - rows.front();
  for (int k = 0; k < nnz; ++k) ja[k] = cols[static_cast<std::size_t>(k)];
  Mat graph;
  check_petsc(MatCreateMPIAdj(s.comm(), m, n, ia, ja, nullptr, &graph), "MatCreateMPIAdj");
  MatPartitioning mp;
  check_petsc(MatPartitioningCreate(s.comm(), &mp), "MatPartitioningCreate");
  check_petsc(MatPartitioningSetAdjacency(mp, graph), "MatPartitioningSetAdjacency");
  check_petsc(MatPartitioningSetNParts(mp, s.size()), "MatPartitioningSetNParts");
  check_petsc(MatPartitioningSetType(mp, type.c_str()),
              ("MatPartitioningSetType(" + type + ")").c_str());
  IS is_part, is_number;
  check_petsc(MatPartitioningApply(mp, &is_part), "MatPartitioningApply");
  check_petsc(ISPartitioningToNumbering(is_part, &is_number), "ISPartitioningToNumbering");
  const PetscInt *p = nullptr, *q = nullptr;
  ISGetIndices(is_part, &p);
  ISGetIndices(is_number, &q);
  part.assign(p, p + m);
  number.assign(q, q + m);
  ISRestoreIndices(is_part, &p);
  ISRestoreIndices(is_number, &q);
  ISDestroy(&is_part);
  ISDestroy(&is_number);
  MatPartitioningDestroy(&mp);
  MatDestroy(&graph);
}

/// A rank's submesh as rank 0 sends it.
struct Payload {
  std::vector<int> header;  ///< nlocal, owned, begin, faces, edges, any_creases, n
  std::vector<int> global, faces, edges;
  std::vector<double> positions;
  std::vector<char> flags;
};

Payload make_payload(const GlobalMesh& g, const std::vector<int>& owner,
                     const std::vector<int>& number, const std::vector<int>& welded_of,
                     const std::vector<int>& rank_faces, const std::vector<int>& rank_edges,
                     const std::vector<char>& flags, int r, int begin, int end) {
  Payload p;
  std::vector<int> verts;  // welded indices, owned first
  for (int f : rank_faces)
    for (int k = 0; k < 3; ++k) verts.push_back(g.F(f, k));
  for (int e : rank_edges)
    for (int v : g.crease_edges[static_cast<std::size_t>(e)]) verts.push_back(v);
  std::sort(verts.begin(), verts.end());
  verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
  // owned: the distributed indices [begin, end) (isolated vertices too)
  std::vector<int> owned(welded_of.begin() + begin, welded_of.begin() + end), ghosts;
  for (int v : verts)
    if (owner[static_cast<std::size_t>(v)] != r) ghosts.push_back(v);
  std::sort(ghosts.begin(), ghosts.end(), [&number](int a, int b) {
    return number[static_cast<std::size_t>(a)] < number[static_cast<std::size_t>(b)];
  });
  std::vector<int> order = owned;
  order.insert(order.end(), ghosts.begin(), ghosts.end());
  std::vector<std::pair<int, int>> lookup;  // (welded, local), sorted
  lookup.reserve(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) lookup.emplace_back(order[i], static_cast<int>(i));
  std::sort(lookup.begin(), lookup.end());
  auto local = [&lookup](int v) {
    return std::lower_bound(lookup.begin(), lookup.end(), std::make_pair(v, -1))->second;
  };
  for (int v : order) {
    p.global.push_back(number[static_cast<std::size_t>(v)]);
    for (int k = 0; k < 3; ++k) p.positions.push_back(g.V(v, k));
    p.flags.push_back(flags[static_cast<std::size_t>(v)]);
  }
  for (int f : rank_faces)
    for (int k = 0; k < 3; ++k) p.faces.push_back(local(g.F(f, k)));
  for (int e : rank_edges)
    for (int v : g.crease_edges[static_cast<std::size_t>(e)]) p.edges.push_back(local(v));
  p.header = {static_cast<int>(order.size()),
              end - begin,
              begin,
              static_cast<int>(rank_faces.size()),
              static_cast<int>(rank_edges.size()),
              g.crease_edges.empty() ? 0 : 1,
              static_cast<int>(g.V.rows())};
  return p;
}

LocalMesh unpack(const Payload& p) {
  LocalMesh m;
  const int nl = p.header[0];
  m.begin = p.header[2];
  m.end = m.begin + p.header[1];
  m.any_creases = p.header[5] != 0;
  m.global_vertices = p.header[6];
  m.global = p.global;
  m.V.resize(nl, 3);
  for (int i = 0; i < nl; ++i)
    for (int k = 0; k < 3; ++k) m.V(i, k) = p.positions[static_cast<std::size_t>(3 * i + k)];
  m.F.resize(p.header[3], 3);
  for (int f = 0; f < p.header[3]; ++f)
    for (int k = 0; k < 3; ++k) m.F(f, k) = p.faces[static_cast<std::size_t>(3 * f + k)];
  m.flags = p.flags;
  for (int e = 0; e < p.header[4]; ++e)
    m.crease_edges.push_back(
        {p.edges[static_cast<std::size_t>(2 * e)], p.edges[static_cast<std::size_t>(2 * e + 1)]});
  return m;
}

template <class T>
void send_vector(const std::vector<T>& v, MPI_Datatype type, int to, int tag, MPI_Comm comm) {
  MPI_Send(v.data(), static_cast<int>(v.size()), type, to, tag, comm);
}

template <class T>
std::vector<T> recv_vector(std::size_t n, MPI_Datatype type, int tag, MPI_Comm comm) {
  std::vector<T> v(n);
  MPI_Recv(v.data(), static_cast<int>(n), type, 0, tag, comm, MPI_STATUS_IGNORE);
  return v;
}

/// Rank 0 builds and sends every rank's payload; each rank returns its own.
LocalMesh scatter_submeshes(const Session& s, const GlobalMesh& g, const std::vector<int>& owner,
                            const std::vector<int>& number) {
  if (!s.root()) {
    Payload p;
    p.header = recv_vector<int>(7, MPI_INT, 1, s.comm());
    const auto nl = static_cast<std::size_t>(p.header[0]);
    p.global = recv_vector<int>(nl, MPI_INT, 2, s.comm());
    p.positions = recv_vector<double>(3 * nl, MPI_DOUBLE, 3, s.comm());
    p.flags = recv_vector<char>(nl, MPI_CHAR, 4, s.comm());
    p.faces = recv_vector<int>(3 * static_cast<std::size_t>(p.header[3]), MPI_INT, 5, s.comm());
    p.edges = recv_vector<int>(2 * static_cast<std::size_t>(p.header[4]), MPI_INT, 6, s.comm());
    return unpack(p);
  }
  const auto size = static_cast<std::size_t>(s.size());
  std::vector<std::vector<int>> faces(size), edges(size);
  for (Eigen::Index f = 0; f < g.F.rows(); ++f) {
    int r[3] = {owner[static_cast<std::size_t>(g.F(f, 0))],
                owner[static_cast<std::size_t>(g.F(f, 1))],
                owner[static_cast<std::size_t>(g.F(f, 2))]};
    for (int k = 0; k < 3; ++k)
      if (std::find(r, r + k, r[k]) == r + k)
        faces[static_cast<std::size_t>(r[k])].push_back(static_cast<int>(f));
  }
  for (std::size_t e = 0; e < g.crease_edges.size(); ++e) {
    const int a = owner[static_cast<std::size_t>(g.crease_edges[e][0])];
    const int b = owner[static_cast<std::size_t>(g.crease_edges[e][1])];
    edges[static_cast<std::size_t>(a)].push_back(static_cast<int>(e));
    if (b != a) edges[static_cast<std::size_t>(b)].push_back(static_cast<int>(e));
  }
  std::vector<char> flags(static_cast<std::size_t>(g.V.rows()), 0);
  for (int v : g.crease_vertices) flags[static_cast<std::size_t>(v)] |= flag_crease;
  for (int v : g.corners) flags[static_cast<std::size_t>(v)] |= flag_corner;
  std::vector<int> begin(size + 1, 0);
  for (int o : owner) ++begin[static_cast<std::size_t>(o) + 1];
  std::partial_sum(begin.begin(), begin.end(), begin.begin());
  std::vector<int> welded_of(number.size());
  for (std::size_t v = 0; v < number.size(); ++v)
    welded_of[static_cast<std::size_t>(number[v])] = static_cast<int>(v);
  LocalMesh mine;
  for (int r = static_cast<int>(size) - 1; r >= 0; --r) {
    const auto ur = static_cast<std::size_t>(r);
    Payload p = make_payload(g, owner, number, welded_of, faces[ur], edges[ur], flags, r, begin[ur],
                             begin[ur + 1]);
    std::vector<int>().swap(faces[ur]);
    if (r == 0) {
      mine = unpack(p);
      break;
    }
    send_vector(p.header, MPI_INT, r, 1, s.comm());
    send_vector(p.global, MPI_INT, r, 2, s.comm());
    send_vector(p.positions, MPI_DOUBLE, r, 3, s.comm());
    send_vector(p.flags, MPI_CHAR, r, 4, s.comm());
    send_vector(p.faces, MPI_INT, r, 5, s.comm());
    send_vector(p.edges, MPI_INT, r, 6, s.comm());
  }
  return mine;
}

/// Gathers the blocks' parts and numbers on rank 0.
void gather_blocks(const Session& s, int n, const std::vector<int>& mine, std::vector<int>& all) {
  std::vector<int> counts(static_cast<std::size_t>(s.size())), displs(counts.size());
  for (int r = 0; r < s.size(); ++r) {
    const auto [b, e] = block(n, s.size(), r);
    counts[static_cast<std::size_t>(r)] = e - b;
    displs[static_cast<std::size_t>(r)] = b;
  }
  if (s.root()) all.resize(static_cast<std::size_t>(n));
  MPI_Gatherv(mine.data(), static_cast<int>(mine.size()), MPI_INT, all.data(), counts.data(),
              displs.data(), MPI_INT, 0, s.comm());
}

}  // namespace

LocalMesh distribute_mesh(const Session& s, const GlobalMesh& g, const std::string& partitioner,
                          std::vector<int>& distributed_of, PartitionReport& report) {
  int n = s.root() ? static_cast<int>(g.V.rows()) : 0;
  MPI_Bcast(&n, 1, MPI_INT, 0, s.comm());
  std::vector<int> xadj, adj;
  if (s.root()) vertex_graph(n, g.F, xadj, adj);
  std::vector<int> owner, number;
  if (s.size() == 1) {
    report.partitioner = "none (1 rank)";
    owner.assign(static_cast<std::size_t>(n), 0);
    number.resize(static_cast<std::size_t>(n));
    std::iota(number.begin(), number.end(), 0);
  } else {
    report.partitioner = choose_partitioner(partitioner);
    std::vector<int> part, num;
    partition_block(s, n, xadj, adj, report.partitioner, part, num);
    gather_blocks(s, n, part, owner);
    gather_blocks(s, n, num, number);
  }
  if (s.root()) {
    report.edge_cut = 0;
    for (int v = 0; v < n; ++v)
      for (int k = xadj[static_cast<std::size_t>(v)]; k < xadj[static_cast<std::size_t>(v) + 1];
           ++k)
        if (owner[static_cast<std::size_t>(v)] !=
            owner[static_cast<std::size_t>(adj[static_cast<std::size_t>(k)])])
          ++report.edge_cut;
    report.edge_cut /= 2;
  }
  std::vector<int>().swap(xadj);
  std::vector<int>().swap(adj);
  LocalMesh m = scatter_submeshes(s, g, owner, number);
  if (s.root()) distributed_of = std::move(number);
  return m;
}

}  // namespace fairmesh::mpi
