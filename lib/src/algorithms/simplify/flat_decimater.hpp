#pragma once
// FlatDecimater: the quadric halfedge-collapse decimation of simplify() on flat
// arrays, the fast path of the default options (see fast_path_supported()).
//
// It makes the same kind of collapses as the OpenMesh path (LazyDecimaterT
// with ModWedgeT, ModSeamQuadricT and ModNormalFlippingT): a vertex v0 is
// removed by collapsing it into a neighbour v1 (halfedge collapse; no vertex
// moves, so every kept vertex keeps its attribute values), in the order of the
// Garland-Heckbert quadric error of the collapse, under the same rules:
//   - topology: OpenMesh's is_collapse_ok and is_collapse_legal (link
//     condition, no boundary vertex into an inner one, no edge between two
//     boundary vertices that is not a boundary edge, valence >= 3, the
//     valence-3 pair vl/vr);
//   - locks: the caller's, borders (lock_border), vertices of more than one
//     fan, and seam junctions; a vertex on one seam curve (two constraint
//     edges: attribute seams, group borders, borders when not locked) moves
//     only along it, and the corners of its faces take the wedge v1 has on
//     their side of the seam;
//   - normals: no face around the collapse turns by more than
//     max_normal_deviation, and (fold_guard) none points against the normal
//     its input face had.
// The mesh is indexed triangles; every vertex keeps a singly linked list of its
// corners (3 f + k) through corner_next, so a collapse re-points v0's corners
// and splices its list into v1's; dead corners are unlinked as lists are
// walked. A heap of vertices is keyed by the smallest cost of their collapses
// (float, as OpenMesh's), updated for the one-ring of every collapse; the
// legality tests run when a vertex is popped (OpenMesh runs them for every
// candidate of every vertex it re-heaps, about 17 per collapse), and a vertex
// whose cheapest collapse is illegal goes back at its best legal one.

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "fairmesh/core/mesh.hpp"
#include "fairmesh/core/progress.hpp"

namespace fairmesh::detail {

struct FlatDecimaterInput {
  const Positions& V;                   ///< centred positions
  const Triangles& F;                   ///< every input face
  const Triangles* corner_wedges;       ///< null without wedges
  const std::vector<int>* face_groups;  ///< null without groups
  const std::vector<bool>* locked;      ///< the caller's locks (null: none)
  bool lock_border = true;
  bool preserve_seams = true;
  double max_normal_deviation = 60.0;  ///< degrees
  double seam_weight = 1.0;            ///< SimplifyOptions::seam_quadric_weight
  bool fold_guard = false;             ///< no face against its input face's normal
};

class FlatDecimater {
 public:
  /// Builds the mesh from the input's faces: faces with repeated corners are
  /// dropped (counted), faces that would repeat a directed edge (a third face
  /// at an edge, or a face against its neighbour's orientation) are kept as
  /// they are with their vertices locked (extra faces, as OpenMesh rejects
  /// them).
  explicit FlatDecimater(const FlatDecimaterInput& in);

  /// Collapses until at most `goal` faces are left or no legal collapse
  /// remains; returns the collapses done. Reports progress, honours
  /// cancellation (ProcessingError::cancelled through Progress::check).
  std::size_t decimate(std::size_t goal, const Progress& progress);

  // --- the mesh and what the report needs
  [[nodiscard]] std::size_t mesh_faces() const { return face_input_.size(); }
  [[nodiscard]] std::size_t live_faces() const { return live_faces_; }
  [[nodiscard]] const std::vector<int>& extra_faces() const { return extra_faces_; }
  [[nodiscard]] std::size_t degenerate_faces() const { return degenerate_; }
  [[nodiscard]] const std::vector<char>& used() const { return used_; }
  /// Used vertices that cannot be removed, and interior constraint edges of the input.
  [[nodiscard]] std::size_t locked_vertices() const;
  [[nodiscard]] std::size_t seam_edges() const { return seam_edges_; }

  /// Calls fn(input_face, corners, wedges) for every live face in face order;
  /// corners are input vertex indices, wedges -1 without wedges.
  template <class Fn>
  void for_each_face(Fn&& fn) const {
    for (std::size_t f = 0; f < face_input_.size(); ++f) {
      if (!alive_[f]) continue;
      const int c = static_cast<int>(3 * f);
      const int w0 = has_wedges_ ? wedge_[c] : -1, w1 = has_wedges_ ? wedge_[c + 1] : -1,
                w2 = has_wedges_ ? wedge_[c + 2] : -1;
      fn(face_input_[f], tri_[c], tri_[c + 1], tri_[c + 2], w0, w1, w2);
    }
  }

 private:
  struct Quadric {
    double a[10] = {};  // xx xy xz yy yz zz x y z c (b terms not doubled)
    void add_plane(double nx, double ny, double nz, double d, double w);
    void operator+=(const Quadric& q);
    [[nodiscard]] double eval(const double* p) const;
  };
  /// A collapse of v0 into v1 with its two faces (fl: v0 -> v1, fr: v1 -> v0;
  /// -1 when missing) and their third vertices.
  struct Collapse {
    int v0 = -1, v1 = -1, fl = -1, fr = -1, vl = -1, vr = -1;
  };

  // construction
  void add_faces(const FlatDecimaterInput& in);
  void classify_vertices(const FlatDecimaterInput& in);
  void find_opposites();
  int closed_fan_size(int first) const;
  void init_quadrics(double seam_weight);
  void add_seam_planes(double seam_weight);
  void init_normals(bool fold_guard);

  // adjacency
  template <class Fn>
  void corners(int v, Fn&& fn);          // fn(corner) over v's live corners, unlinking dead ones
  int face_with_halfedge(int a, int b);  // the live face with a -> b, or -1
  bool has_halfedge(int a, int b) { return face_with_halfedge(a, b) >= 0; }
  bool edge_is_constraint(int a, int b);
  void load_fan(int v);
  int wedge_at(int f, int v) const;
  void update_vertex(int v);

  // collapses
  bool find_collapse(int v0, int v1, Collapse& c) const;
  bool topology_ok(const Collapse& c);
  bool rules_ok(const Collapse& c);
  bool normals_ok(const Collapse& c) const;
  float cost(int v0, int v1) const;
  void heap_vertex(int v);
  bool best_collapse(int v, Collapse& best, float& best_cost);
  void collapse(const Collapse& c);
  void carry_wedges(const Collapse& c);
  void splice_corners(int v0, int v1);

  // heap of vertices keyed by their best collapse's cost
  void heap_up(int pos);
  void heap_down(int pos);
  void heap_set(int v, float key);
  void heap_remove(int v);

  const Positions& Vin_;
  bool has_wedges_ = false, has_groups_ = false, preserve_seams_ = true, lock_border_ = true;
  bool constraints_change_ = true;  ///< degrees need updating after collapses
  double min_cos_ = 0.5;
  std::vector<double> xyz_;  ///< 3 per vertex
  std::vector<int> tri_;     ///< 3 per mesh face: vertex indices
  std::vector<int> wedge_;   ///< 3 per mesh face, with wedges
  std::vector<int> group_;   ///< per mesh face, with groups
  std::vector<int> face_input_;
  std::vector<char> alive_;
  std::vector<int> corner_next_, head_;
  std::vector<float> normal_, origin_normal_;  ///< 3 per mesh face
  std::vector<Quadric> quadric_;
  std::vector<double> self_cost_;  ///< every vertex's quadric at its own position
  std::vector<int> opposite_;      ///< construction only: the opposite halfedge of every corner
  std::vector<char> constraint_;   ///< construction only: the edge of every corner's halfedge
  std::vector<char> used_, user_locked_, locked_, boundary_, dead_;
  std::vector<signed char> degree_;
  std::vector<int> face_count_;  ///< live faces at every vertex
  std::vector<int> extra_faces_;
  std::size_t degenerate_ = 0, seam_edges_ = 0, live_faces_ = 0;
  // heap
  struct HeapEntry {
    float key;
    int vertex;
  };
  std::vector<HeapEntry> heap_;
  std::vector<int> heap_pos_;
  // scratch
  struct FanCorner {
    int corner, next, prev;  ///< a corner of the loaded vertex, its face's other two vertices
  };
  std::vector<FanCorner> fan_;  ///< load_fan()
  std::vector<int> ring_;       ///< load_fan(): the loaded vertex's neighbours
  std::vector<int> candidates_, support_;
  std::vector<std::pair<int, int>> wedge_faces_;  ///< (corner, wedge) of carry_wedges
};

}  // namespace fairmesh::detail
