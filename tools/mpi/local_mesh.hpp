#pragma once
// A rank's part of the mesh: the vertices it owns (a contiguous block of the
// distributed numbering), the faces incident to them and the ghost ring (the
// other vertices of those faces). Every per-vertex quantity of an owned vertex
// that depends on its one-ring — its Laplacian row (any weight scheme), whether
// it lies on a boundary or a non-manifold edge, whether a face uses it — is
// computed from this submesh exactly as from the whole mesh, so the rows of
// the global problem do not depend on the number of ranks.
//
// Distribution (distribute_mesh): rank 0 holds the welded mesh and its
// features (read-and-scatter, for meshes that fit one machine). The vertex
// graph is handed to PETSc's MatPartitioning in contiguous blocks (PT-Scotch
// in Debian's PETSc; ParMETIS is not packaged), the parts are renumbered
// contiguously (ISPartitioningToNumbering), and rank 0 sends each rank its
// submesh.

#include <array>
#include <string>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "mpi_session.hpp"

namespace fairmesh::mpi {

/// The welded mesh on rank 0 (empty elsewhere) and its features.
struct GlobalMesh {
  Positions V;  ///< #V by 3
  Triangles F;  ///< #F by 3
  std::vector<std::array<int, 2>> crease_edges;
  std::vector<int> corners;
  std::vector<int> crease_vertices;
};

/// Per-vertex feature flags of LocalMesh::flags.
enum VertexFlag : char { flag_corner = 1, flag_crease = 2 };

struct LocalMesh {
  int global_vertices = 0;
  /// Owned vertices: distributed indices [begin, end), local indices [0, end - begin).
  int begin = 0, end = 0;
  /// Distributed index of every local vertex (owned first, in order, then ghosts).
  std::vector<int> global;
  Positions V;              ///< local positions
  Triangles F;              ///< local indices: every face with an owned vertex
  std::vector<char> flags;  ///< VertexFlag bits per local vertex
  /// Crease edges with an owned endpoint (local indices).
  std::vector<std::array<int, 2>> crease_edges;
  /// The whole mesh has crease edges (the curve rows replace Laplacian rows).
  bool any_creases = false;

  [[nodiscard]] int owned() const { return end - begin; }
  [[nodiscard]] int ghosts() const { return static_cast<int>(global.size()) - owned(); }
};

struct PartitionReport {
  std::string partitioner;  ///< the MatPartitioning type used
  int edge_cut = 0;         ///< graph edges between parts (rank 0)
};

/// Partitions and scatters rank 0's mesh (collective). On rank 0,
/// `distributed_of` receives the distributed index of every welded vertex.
LocalMesh distribute_mesh(const Session& session, const GlobalMesh& mesh,
                          const std::string& partitioner, std::vector<int>& distributed_of,
                          PartitionReport& report);

}  // namespace fairmesh::mpi
