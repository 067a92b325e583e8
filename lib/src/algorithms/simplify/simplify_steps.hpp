#pragma once
// The steps of the low-level simplify() and the state they share. simplify()
// (simplify.cpp) runs them in this order:
//
//   check_inputs     the constraints' sizes, face indices and finite positions
//   prepare          centre a mesh far from the origin, build the halfedge mesh, the
//                    modules' shared state (wedges, groups, locks, seams), the face target,
//                    the input's closest-point tree, crease graph and the vertices the
//                    remeshing may move
//   Decimation       the decimater with its modules (quadrics, wedges, normals, creases,
//                    Hausdorff), initialised
//   decimate         quadric decimation to the target (or to the error bound)
//   refine_creases   crease splits, flips and compensating collapses (crease_refine;
//                    simplify_crease.cpp)
//   remesh           the remeshing over the input vertices (remesh_iterations)
//   flip_pass        the final flat-edge flips (flip_angle)
//   rebuild_output   the result's vertices, faces, wedges and origins, in input order
//   measure_error    the two-sided distance between the result and the input, and
//                    the folds (faces turned over against the input)
//   check_target     the warning when the face target was not reached
//
// Each step reads and writes the SimplifyState; a test can run a prefix of them.
// simplify_attempt() runs them all but check_target; simplify_held()
// (simplify_cap.cpp) runs attempts until the measured distance holds
// (SimplifyOptions::max_distance, the error target's max_error).

#include <array>
#include <chrono>
#include <cstddef>
#include <optional>
#include <utility>
#include <vector>

#include "fairmesh/core/mesh.hpp"  // before the OpenMesh headers of decimate_modules.hpp
//
#include <OpenMesh/Tools/Decimater/ModHausdorffT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>

#include "algorithms/simplify/decimate_modules.hpp"
#include "algorithms/simplify/lazy_decimater.hpp"
#include "fairmesh/algorithms/simplify.hpp"
#include "fairmesh/core/progress.hpp"
#include "fairmesh/geometry/closest_point.hpp"
#include "geometry/mesh_topology.hpp"

namespace fairmesh::detail {

/// The input surface as measure_error() compares results with it (centred like
/// SimplifyState::V, faces without repeated corners): shared by the attempts
/// of a search, its tree (face indices: rows of F) built on first use, after
/// the first decimation, whose memory is free then.
class InputSurface {
 public:
  InputSurface(Positions V, Triangles F) : V_(std::move(V)), F_(std::move(F)) {}
  [[nodiscard]] const Positions& V() const { return V_; }
  [[nodiscard]] const Triangles& F() const { return F_; }
  [[nodiscard]] const ClosestPointTree& tree() const;

 private:
  Positions V_;
  Triangles F_;
  mutable std::optional<ClosestPointTree> tree_;
};

/// Which decimater simplify_attempt() runs: the flat-array one when
/// fast_path_supported() (automatic), or OpenMesh's always.
enum class Decimator { automatic, openmesh };

/// Everything the steps of simplify() share, in the order the steps fill it.
struct SimplifyState {
  SimplifyState(const Positions& input_positions, const Triangles& faces,
                const SimplifyOptions& options, const SimplifyConstraints& constraints,
                const Progress& progress);
  SimplifyState(const SimplifyState&) = delete;
  SimplifyState& operator=(const SimplifyState&) = delete;

  // --- the call's arguments
  const Positions& input;  ///< the caller's positions (the result's rows are copied from them)
  const Triangles& F;
  const SimplifyOptions& options;
  const SimplifyConstraints& constraints;
  const Progress& progress;
  Eigen::Index nv = 0, nf = 0;
  bool has_wedges = false;  ///< constraints.corner_wedges given
  /// Set before prepare() by the search (simplify_held): the face count to stop
  /// at instead of the options' target (ratio, faces), or to stop the error
  /// target's decimation at as well; 0 = the options' own target.
  std::size_t face_floor = 0;
  /// Measure even with measure_error off (the search needs the distance).
  bool force_measure = false;
  /// The input surface measure_error() uses (built there when null).
  const InputSurface* surface = nullptr;

  // --- prepare(): centring
  /// Subtracted from the input: the bounding box's centre for a mesh further from the
  /// origin than its own size, else zero.
  Eigen::RowVector3d center = Eigen::RowVector3d::Zero();
  Positions V;  ///< input - center: what the mesh is built from and measured in
  std::chrono::steady_clock::time_point t0;  ///< start of the decimation (SimplifyReport::seconds)

  // --- prepare(): the halfedge mesh; faces OpenMesh rejects are carried along untouched
  DecimationMesh m;
  std::vector<TriMesh::VertexHandle> vh;  ///< the TriMesh vertex of every input vertex
  std::vector<int> face_input;            ///< TriMesh face -> input face
  std::vector<int> extra_faces;           ///< input faces kept as they are
  std::vector<bool> used;                 ///< input vertex in a face without repeated corners
  std::vector<bool> locked;               ///< input vertex of a non-manifold face

  // --- prepare(): the modules' shared state and the target
  DecimateState state;
  std::size_t mesh_faces = 0;    ///< faces of the TriMesh before decimation
  std::size_t target_faces = 0;  ///< SimplifyReport::target_faces
  std::size_t goal = 0;          ///< the TriMesh's share of target_faces (at least 1)

  // --- prepare(): what the error estimate, the crease refinement and the remeshing need
  bool need_error = false;  ///< error-bounded flips (flip_angle and flip_error_growth)
  bool refine = false;      ///< crease_refine on a non-empty mesh
  bool remesh = false;      ///< remesh_iterations on a non-empty mesh
  std::optional<Triangles> proper_faces;       ///< input_faces(), once built
  std::optional<ClosestPointTree> input_tree;  ///< over the input (need_error/refine/remesh)
  std::vector<std::vector<int>> crease;        ///< input crease graph (refine/remesh)
  VertexFaces vertex_faces;                    ///< input faces of every vertex
  std::vector<char> movable;  ///< input vertices the remeshing may insert or move to
  /// origin[v]: the input vertex TriMesh vertex v stands for (the remeshing moves some).
  std::vector<int> origin;

  // --- decimate() and after
  std::vector<double> error;  ///< per face (handle index), when estimated
  std::size_t collapses = 0;

  SimplifyResult result;
};

/// The decimater and its modules over SimplifyState::m, added and initialised
/// (throws ProcessingError when the decimater cannot be initialised). Needs the
/// face normals requested. Lives from decimate() to the end of remesh().
struct Decimation {
  explicit Decimation(SimplifyState& s);

  LazyDecimaterT<DecimationMesh> decimater;
  ModWedgeT<DecimationMesh>::Handle wedge;
  ModSeamQuadricT<DecimationMesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<DecimationMesh>::Handle normal;
  OpenMesh::Decimater::ModHausdorffT<DecimationMesh>::Handle hausdorff;  ///< error target
  ModCreaseT<DecimationMesh>::Handle crease;  ///< crease_refine's second decimation
};

/// Checks the constraints' sizes, the face indices and the positions against each
/// other; throws InvalidArgument.
void check_inputs(const Positions& V, const Triangles& F, const SimplifyConstraints& constraints);

/// The centre the mesh is simplified around: the bounding box's centre when it is
/// further from the origin than the box's diagonal, else zero (see prepare()).
Eigen::RowVector3d far_center(const Positions& V);

/// prepare(): every step up to the decimation (centre, build_mesh, init_constraints,
/// set_target, prepare_error_inputs).
void prepare(SimplifyState& s);
void centre(SimplifyState& s);
void build_mesh(SimplifyState& s);
/// The used input vertices and the diagonal over them (SimplifyState::used set).
void measure_input(SimplifyState& s);
void init_constraints(SimplifyState& s);
void set_target(SimplifyState& s);
void prepare_error_inputs(SimplifyState& s);

/// The input's faces without repeated corners, built on first use.
const Triangles& input_faces(SimplifyState& s);

/// Every face's distance to the input, estimated from both sides: the input
/// vertices whose closest point lies on the face, and the face's centroid and
/// edge midpoints (its corners are input vertices); indexed by face handle.
std::vector<double> estimate_errors(const SimplifyState& s);

void decimate(SimplifyState& s, Decimation& d);
void refine_creases(SimplifyState& s, Decimation& d);
void remesh(SimplifyState& s);
void flip_pass(SimplifyState& s);
void rebuild_output(SimplifyState& s);

/// The decimated faces over input vertices with their corner wedges (-1
/// without); SimplifyResult::face_origin holds their input faces.
struct OutputFaces {
  std::vector<std::array<int, 3>> faces, wedges;
};
/// rebuild_output's second half: appends the extra faces, keeps the used
/// vertices in input order and fills the result and its counts.
void assemble_output(SimplifyState& s, OutputFaces& out);

/// Whether the flat-array decimater (flat_decimate) does what the options ask:
/// the ratio and faces targets without min_angle, max_valence, flip_angle,
/// crease_refine and remesh_iterations (the defaults).
bool fast_path_supported(const SimplifyOptions& options);
/// The fast path's steps from centre() to the output (simplify_flat.cpp):
/// the flat-array decimater with the OpenMesh path's rules, then
/// assemble_output; measure_error follows as on the OpenMesh path.
void flat_decimate(SimplifyState& s);
void measure_error(SimplifyState& s);
void check_target(SimplifyState& s);
/// check_target() of a finished report (target_faces: the options' own face target).
void check_target(SimplifyReport& report, const SimplifyOptions& options, std::size_t target_faces);

/// Faces of (V, F) (positions where the input surface is) turned over against
/// the input surface `in` (whose faces are those of `input_F` over `input_V`):
/// see SimplifyReport::folds. face_origin: the input face (row of input_F)
/// every face descends from.
std::size_t count_folds(const InputSurface& in, const Positions& input_V, const Triangles& input_F,
                        const Positions& V, const Triangles& F,
                        const std::vector<int>& face_origin);

/// One complete simplification (every step but check_target), stopped at
/// face_floor faces when that is not 0 (see SimplifyState::face_floor);
/// measured against `surface` when given.
SimplifyResult simplify_attempt(const Positions& V, const Triangles& F,
                                const SimplifyOptions& options,
                                const SimplifyConstraints& constraints, const Progress& progress,
                                std::size_t face_floor, bool force_measure,
                                const InputSurface* surface,
                                Decimator decimator = Decimator::automatic);

/// simplify() after the checks: one attempt, or with a distance to hold (the
/// cap or the error target) a search over the face count (simplify_cap.cpp),
/// then check_target.
SimplifyResult simplify_held(const Positions& V, const Triangles& F, const SimplifyOptions& options,
                             const SimplifyConstraints& constraints, const Progress& progress,
                             Decimator decimator = Decimator::automatic);

/// Edge-flip pass (SimplifyOptions::flip_angle): flips interior, non-seam
/// edges between faces whose normals differ by at most `max_angle` when the
/// flip raises the smaller of the pair's smallest angles, within `tolerance`
/// of accumulated surface motion or, with `error` (per face), within
/// `error_bound`. Returns the flips done. See simplify_steps.cpp.
std::size_t flip_flat_edges(TriMesh& m, DecimateState& s, double max_angle, double tolerance,
                            int max_valence, std::vector<double> error, double error_bound);

}  // namespace fairmesh::detail
