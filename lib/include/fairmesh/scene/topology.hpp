#pragma once
// Topology analysis of a welded mesh: counts, connected components, boundary
// loops, non-manifold and degenerate elements, Euler characteristic and genus.
//
// Everything is counted on the INPUT connectivity: split copies made by weld()
// are merged back into their parent vertex and faces keep their source
// orientation, so a non-manifold edge or vertex is reported as such even though
// the TriMesh holds it as separate pieces.

#include <array>
#include <cstddef>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/scene/weld.hpp"

namespace fairmesh {

/// One connected component (faces connected through shared vertices).
struct ComponentTopology {
  std::size_t vertices = 0;
  std::size_t edges = 0;
  std::size_t faces = 0;
  std::size_t boundary_edges = 0;
  std::size_t boundary_loops = 0;
  /// No non-manifold edge or vertex.
  bool manifold = true;
  /// The faces can be oriented consistently (checked across manifold edges).
  bool orientable = true;
  /// The faces are oriented consistently as given.
  bool consistently_oriented = true;
  /// No boundary edge.
  bool closed = false;
  /// V - E + F of the component.
  long euler_characteristic = 0;
  /// (2 - chi - boundary_loops) / 2 for manifold orientable components; -1 where
  /// undefined (non-manifold or non-orientable, or a non-integer result).
  int genus = -1;
};

struct TopologyReport {
  std::size_t vertices = 0;  ///< welded vertices (split copies not counted), isolated included
  std::size_t faces = 0;     ///< triangles
  std::size_t edges = 0;     ///< distinct undirected edges
  std::size_t boundary_edges = 0;  ///< edges with exactly one face
  /// Closed chains of boundary edges (holes and outer borders), traced through
  /// the faces around each vertex: the boundary loops of the surface you get by
  /// splitting every pinch vertex into one copy per fan. Two holes of a file that
  /// only touch because welding merged a vertex of each stay two loops; where one
  /// fan's two border edges belong to different holes, the holes join into one
  /// loop. Around non-manifold edges the continuation is arbitrary.
  std::size_t boundary_loops = 0;
  std::size_t nonmanifold_edges = 0;  ///< edges with more than two faces
  /// Vertices whose faces do not form a single fan (disk or half-disk): pinch
  /// points where several fans meet, and the ends of non-manifold edges.
  std::size_t nonmanifold_vertices = 0;
  /// Manifold edges whose two faces traverse them in the same direction.
  std::size_t orientation_conflicts = 0;
  /// Faces with (near) zero area: twice the area <= 1e-12 * (longest edge)^2.
  std::size_t degenerate_faces = 0;
  std::size_t isolated_vertices = 0;  ///< vertices used by no face
  /// V - E + F over the whole mesh (isolated vertices included).
  long euler_characteristic = 0;
  /// Components ordered by their first face.
  std::vector<ComponentTopology> components;
  /// Axis-aligned bounding box of all vertices (zeros for an empty mesh).
  std::array<double, 3> bbox_min{0, 0, 0};
  std::array<double, 3> bbox_max{0, 0, 0};
  /// Mean length of the distinct edges (0 without edges).
  double mean_edge_length = 0.0;
};

/// Analyses the welded mesh on its input connectivity (see the file comment).
TopologyReport analyze_topology(const WeldedMesh& welded);

/// Analyses a TriMesh as it is (deleted elements skipped).
TopologyReport analyze_topology(const TriMesh& mesh);

}  // namespace fairmesh
