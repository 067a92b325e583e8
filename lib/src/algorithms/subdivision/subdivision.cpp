// Uniform refinement with OpenSubdiv's Far API: TopologyDescriptor ->
// TopologyRefiner -> RefineUniform, stencils composed from PrimvarRefinerReal<double> weights,
// limit masks and face-varying data through PrimvarRefinerReal<double>.

#include "fairmesh/algorithms/subdivision.hpp"

#include <opensubdiv/far/error.h>
#include <opensubdiv/far/primvarRefiner.h>
#include <opensubdiv/far/topologyDescriptor.h>
#include <opensubdiv/far/topologyRefinerFactory.h>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "fairmesh/core/error.hpp"
#include "geometry/polygon.hpp"

namespace fairmesh {

namespace Far = OpenSubdiv::Far;
namespace Sdc = OpenSubdiv::Sdc;

namespace {

// ---------------------------------------------------------------- OpenSubdiv messages

// OpenSubdiv reports problems through process-wide callbacks (its default
// handler prints to stdout and exits on fatal errors). We install ours and keep
// the messages of the current thread's call, so they can end up in an exception.
thread_local std::vector<std::string>* tls_osd_messages = nullptr;

void osd_error_callback(Far::ErrorType, const char* message) {
  if (tls_osd_messages) tls_osd_messages->emplace_back(message ? message : "unknown error");
}
void osd_warning_callback(const char* message) {
  if (tls_osd_messages) tls_osd_messages->emplace_back(message ? message : "unknown warning");
}

class OsdMessageScope {
 public:
  OsdMessageScope() {
    Far::SetErrorCallback(osd_error_callback);
    Far::SetWarningCallback(osd_warning_callback);
    previous_ = tls_osd_messages;
    tls_osd_messages = &messages_;
  }
  ~OsdMessageScope() { tls_osd_messages = previous_; }
  OsdMessageScope(const OsdMessageScope&) = delete;
  OsdMessageScope& operator=(const OsdMessageScope&) = delete;
  [[nodiscard]] const std::vector<std::string>& messages() const { return messages_; }
  [[nodiscard]] std::string joined() const {
    std::string s;
    for (const auto& m : messages_) s += (s.empty() ? "" : "; ") + m;
    return s;
  }

 private:
  std::vector<std::string> messages_;
  std::vector<std::string>* previous_ = nullptr;
};

// ---------------------------------------------------------------- primvar adaptors

// A row of a dense row-major buffer, the value type PrimvarRefiner works on.
struct RowRef {
  double* p;
  int d;
  void Clear() const {
    for (int k = 0; k < d; ++k) p[k] = 0.0;
  }
  void AddWithWeight(const RowRef& src, double w) const {
    for (int k = 0; k < d; ++k) p[k] += w * src.p[k];
  }
};

struct RowBuffer {
  std::vector<double> data;
  int d = 0;
  RowBuffer(std::size_t rows, int dim) : data(rows * static_cast<std::size_t>(dim), 0.0), d(dim) {}
  RowRef operator[](int i) { return {data.data() + static_cast<std::size_t>(i) * d, d}; }
  RowRef operator[](int i) const {
    return {const_cast<double*>(data.data()) + static_cast<std::size_t>(i) * d, d};
  }
  [[nodiscard]] std::size_t rows() const {
    return d > 0 ? data.size() / static_cast<std::size_t>(d) : 0;
  }
};

RowBuffer to_buffer(const Eigen::MatrixXd& m) {
  RowBuffer b(static_cast<std::size_t>(m.rows()), static_cast<int>(m.cols()));
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index k = 0; k < m.cols(); ++k)
      b.data[static_cast<std::size_t>(i * m.cols() + k)] = m(i, k);
  return b;
}

Eigen::MatrixXd to_matrix(const RowBuffer& b) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(b.rows()), b.d);
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index k = 0; k < m.cols(); ++k)
      m(i, k) = b.data[static_cast<std::size_t>(i * b.d + k)];
  return m;
}

// Records the weights PrimvarRefiner applies, one matrix row per destination
// vertex: the limit masks become a sparse matrix.
struct IndexSource {
  int index;
};
struct IndexSources {
  IndexSource operator[](int i) const { return {i}; }
};
struct MaskRow {
  std::vector<Eigen::Triplet<double>>* out;
  int row;
  void Clear() const {}
  void AddWithWeight(const IndexSource& s, double w) const {
    if (w != 0.0) out->emplace_back(row, s.index, w);
  }
};
struct MaskRows {
  std::vector<Eigen::Triplet<double>>* out;
  MaskRow operator[](int i) const { return {out, i}; }
};

// Records one level of PrimvarRefiner::Interpolate as sparse rows: each child
// vertex is a weighted sum of parent vertices and, for Catmull-Clark edge and
// vertex points, of child face points computed earlier in the same level
// (those references are expanded into their parent weights). PrimvarRefiner
// writes one child vertex at a time (Clear, then its weights), so the rows are
// appended to one flat buffer.
struct LevelRows {
  std::vector<std::pair<int, double>> entries;
  std::vector<std::size_t> begin, end;  // per child vertex
  int current = -1;
  bool interleaved = false;  // a row written after another row was started
  void start(int row) {
    current = row;
    begin[static_cast<std::size_t>(row)] = end[static_cast<std::size_t>(row)] = entries.size();
  }
  void add(int row, int col, double w) {
    if (row != current) interleaved = true;
    entries.emplace_back(col, w);
    end[static_cast<std::size_t>(row)] = entries.size();
  }
};
struct LevelRow {
  LevelRows* s;
  int row;
  void Clear() const { s->start(row); }
  void AddWithWeight(const IndexSource& src, double w) const {
    if (w != 0.0) s->add(row, src.index, w);
  }
  void AddWithWeight(const LevelRow& other, double w) const {
    if (w == 0.0) return;
    const auto o = static_cast<std::size_t>(other.row);
    for (std::size_t k = s->begin[o]; k < s->end[o]; ++k) {
      const auto [c, x] = s->entries[k];  // a copy: add() may reallocate
      s->add(row, c, w * x);
    }
  }
};
struct LevelRowsRef {
  LevelRows* s;
  LevelRow operator[](int i) const { return {s, i}; }
};

// The rows as a compressed row-major matrix: columns sorted, repeats summed.
SparseMatrix to_sparse(LevelRows& level, Eigen::Index cols) {
  const std::size_t rows = level.begin.size();
  SparseMatrix M(static_cast<Eigen::Index>(rows), cols);
  M.resizeNonZeros(static_cast<Eigen::Index>(level.entries.size()));
  int* outer = M.outerIndexPtr();
  int* inner = M.innerIndexPtr();
  double* values = M.valuePtr();
  int n = 0;
  outer[0] = 0;
  for (std::size_t i = 0; i < rows; ++i) {
    auto* b = level.entries.data() + level.begin[i];
    auto* e = level.entries.data() + level.end[i];
    std::sort(b, e, [](const auto& x, const auto& y) { return x.first < y.first; });
    for (auto* p = b; p < e; ++p) {
      if (p > b && p->first == p[-1].first) {
        values[n - 1] += p->second;
      } else {
        inner[n] = p->first;
        values[n] = p->second;
        ++n;
      }
    }
    outer[i + 1] = n;
  }
  M.resizeNonZeros(n);
  return M;
}

// ---------------------------------------------------------------- option mapping

Sdc::SchemeType to_osd(SubdivisionScheme s) {
  switch (s) {
    case SubdivisionScheme::loop:
      return Sdc::SCHEME_LOOP;
    case SubdivisionScheme::bilinear:
      return Sdc::SCHEME_BILINEAR;
    case SubdivisionScheme::catmark:
      break;
  }
  return Sdc::SCHEME_CATMARK;
}

Sdc::Options to_osd(const SubdivisionOptions& o) {
  Sdc::Options so;
  switch (o.boundary) {
    case BoundaryInterpolation::none:
      so.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_NONE);
      break;
    case BoundaryInterpolation::edge_only:
      so.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_ONLY);
      break;
    case BoundaryInterpolation::edge_and_corner:
      so.SetVtxBoundaryInterpolation(Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER);
      break;
  }
  switch (o.face_varying) {
    case FVarInterpolation::none:
      so.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_NONE);
      break;
    case FVarInterpolation::corners_only:
      so.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_CORNERS_ONLY);
      break;
    case FVarInterpolation::corners_plus1:
      so.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_CORNERS_PLUS1);
      break;
    case FVarInterpolation::corners_plus2:
      so.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_CORNERS_PLUS2);
      break;
    case FVarInterpolation::boundaries:
      so.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_BOUNDARIES);
      break;
    case FVarInterpolation::all:
      so.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_ALL);
      break;
  }
  so.SetCreasingMethod(o.crease_method == CreaseMethod::chaikin ? Sdc::Options::CREASE_CHAIKIN
                                                                : Sdc::Options::CREASE_UNIFORM);
  so.SetTriangleSubdivision(o.triangle_subdivision == TriangleSubdivision::smooth
                                ? Sdc::Options::TRI_SUB_SMOOTH
                                : Sdc::Options::TRI_SUB_CATMARK);
  return so;
}

std::string cage_label(const Cage& cage) {
  return cage.name.empty() ? std::string("cage") : "cage '" + cage.name + "'";
}

// ---------------------------------------------------------------- validation

// Checks every precondition OpenSubdiv would otherwise handle by printing or
// asserting; returns the predicted number of fine faces.
std::size_t validate(const Cage& cage, const SubdivisionOptions& o) {
  const std::string who = cage_label(cage);
  if (o.levels < 0 || o.levels > 10)
    throw InvalidArgument(who + ": subdivision levels must be in 0..10 (got " +
                          std::to_string(o.levels) + ")");
  const std::size_t nv = cage.vertex_count();
  if (nv == 0 || cage.face_sizes.empty()) throw InvalidArgument(who + ": has no faces");
  if (nv > static_cast<std::size_t>(std::numeric_limits<int>::max() / 2))
    throw InvalidArgument(who + ": too many vertices for OpenSubdiv");
  if (!cage.positions.allFinite()) throw InvalidArgument(who + ": positions contain NaN or Inf");
  std::size_t corners = 0;
  std::size_t level1_faces = 0;
  for (std::size_t f = 0; f < cage.face_sizes.size(); ++f) {
    const std::uint32_t n = cage.face_sizes[f];
    if (n < 3)
      throw InvalidArgument(who + ": face " + std::to_string(f) + " has " + std::to_string(n) +
                            " corners (need at least 3)");
    if (o.scheme == SubdivisionScheme::loop && n != 3)
      throw InvalidArgument(who + ": Loop subdivision needs an all-triangle cage, but face " +
                            std::to_string(f) + " has " + std::to_string(n) +
                            " corners (use the Catmull-Clark scheme, or triangulate the cage)");
    corners += n;
    level1_faces += (o.scheme == SubdivisionScheme::loop) ? 4 : n;
  }
  if (corners != cage.face_indices.size())
    throw InvalidArgument(who + ": face sizes add up to " + std::to_string(corners) +
                          " corners but " + std::to_string(cage.face_indices.size()) +
                          " indices were given");
  std::unordered_set<std::uint64_t> edges;
  edges.reserve(corners);
  std::size_t c = 0;
  for (std::size_t f = 0; f < cage.face_sizes.size(); ++f) {
    const std::uint32_t n = cage.face_sizes[f];
    for (std::uint32_t i = 0; i < n; ++i) {
      const std::uint32_t a = cage.face_indices[c + i];
      if (a >= nv)
        throw InvalidArgument(who + ": face " + std::to_string(f) + " refers to vertex " +
                              std::to_string(a) + " of " + std::to_string(nv));
      for (std::uint32_t j = i + 1; j < n; ++j)
        if (cage.face_indices[c + j] == a)
          throw InvalidArgument(who + ": face " + std::to_string(f) + " repeats vertex " +
                                std::to_string(a));
      edges.insert(detail::edge_key(a, cage.face_indices[c + (i + 1) % n]));
    }
    c += n;
  }
  auto check_sharpness = [&](double s, const std::string& what) {
    if (!std::isfinite(s) || s < 0.0)
      throw InvalidArgument(who + ": " + what + " has sharpness " + std::to_string(s) +
                            " (must be >= 0; >= 10 is infinitely sharp)");
  };
  for (std::size_t i = 0; i < cage.creases.size(); ++i) {
    const auto& e = cage.creases[i];
    const std::string what = "crease " + std::to_string(i) + " (" + std::to_string(e.v0) + "-" +
                             std::to_string(e.v1) + ")";
    if (e.v0 >= nv || e.v1 >= nv)
      throw InvalidArgument(who + ": " + what + " refers to a missing vertex");
    if (!edges.count(detail::edge_key(e.v0, e.v1)))
      throw InvalidArgument(who + ": " + what + " is not an edge of the cage");
    check_sharpness(e.sharpness, what);
  }
  for (std::size_t i = 0; i < cage.corners.size(); ++i) {
    const auto& v = cage.corners[i];
    const std::string what =
        "corner " + std::to_string(i) + " (vertex " + std::to_string(v.vertex) + ")";
    if (v.vertex >= nv) throw InvalidArgument(who + ": " + what + " refers to a missing vertex");
    check_sharpness(v.sharpness, what);
  }
  for (const auto& ch : cage.face_varying) {
    const std::string what = "face-varying channel '" + ch.name + "'";
    if (ch.indices.size() != corners)
      throw InvalidArgument(who + ": " + what + " has " + std::to_string(ch.indices.size()) +
                            " corner indices, expected " + std::to_string(corners));
    if (ch.values.rows() == 0 || ch.values.cols() == 0)
      throw InvalidArgument(who + ": " + what + " has no values");
    for (std::uint32_t idx : ch.indices)
      if (idx >= static_cast<std::uint64_t>(ch.values.rows()))
        throw InvalidArgument(who + ": " + what + " refers to value " + std::to_string(idx) +
                              " of " + std::to_string(ch.values.rows()));
    if (!ch.values.allFinite()) throw InvalidArgument(who + ": " + what + " contains NaN or Inf");
  }
  // Predicted fine faces (the first level turns n-gons into n quads).
  double fine = static_cast<double>(cage.face_sizes.size());
  if (o.levels > 0) fine = static_cast<double>(level1_faces) * std::pow(4.0, o.levels - 1);
  if (fine > static_cast<double>(o.max_fine_faces))
    throw InvalidArgument(who + ": " + std::to_string(o.levels) + " levels would create " +
                          std::to_string(static_cast<long long>(fine)) +
                          " faces, more than the limit of " + std::to_string(o.max_fine_faces));
  return static_cast<std::size_t>(fine);
}

std::uint32_t to_u32(Far::Index i) {
  return static_cast<std::uint32_t>(i);
}

// A * B for row-major sparse matrices with short rows (limit masks times
// stencils): a dense accumulator and a marker per row, exact zeros dropped.
// Eigen's pruned product was 20x slower here.
SparseMatrix compose(const SparseMatrix& A, const SparseMatrix& B) {
  const auto rows = A.rows(), cols = B.cols();
  std::vector<int> marker(static_cast<std::size_t>(cols), -1), touched;
  std::vector<double> acc(static_cast<std::size_t>(cols), 0.0);
  // Written straight into the result's storage (no copy of the large arrays):
  // estimate, each row of A mixes a few rows of B, which overlap.
  const double per_row = B.rows() > 0 ? static_cast<double>(B.nonZeros()) / B.rows() : 0.0;
  Eigen::Index capacity = static_cast<Eigen::Index>(2.0 * per_row * rows) + 16;
  SparseMatrix M(rows, cols);
  M.resizeNonZeros(capacity);
  Eigen::Index n = 0;
  M.outerIndexPtr()[0] = 0;
  for (Eigen::Index i = 0; i < rows; ++i) {
    touched.clear();
    for (SparseMatrix::InnerIterator a(A, i); a; ++a)
      for (SparseMatrix::InnerIterator b(B, a.col()); b; ++b) {
        const auto c = static_cast<std::size_t>(b.col());
        if (marker[c] != static_cast<int>(i)) {
          marker[c] = static_cast<int>(i);
          acc[c] = 0.0;
          touched.push_back(static_cast<int>(c));
        }
        acc[c] += a.value() * b.value();
      }
    std::sort(touched.begin(), touched.end());
    if (n + static_cast<Eigen::Index>(touched.size()) > capacity) {
      capacity = 2 * capacity + static_cast<Eigen::Index>(touched.size());
      M.resizeNonZeros(capacity);  // keeps the entries written so far
    }
    int* inner = M.innerIndexPtr();
    double* values = M.valuePtr();
    for (int c : touched)
      if (acc[static_cast<std::size_t>(c)] != 0.0) {
        inner[n] = c;
        values[n] = acc[static_cast<std::size_t>(c)];
        ++n;
      }
    M.outerIndexPtr()[i + 1] = static_cast<int>(n);
  }
  M.resizeNonZeros(n);
  return M;
}

}  // namespace

namespace {

// ---- descriptor: the cage's faces, creases, corners and face-varying channels
// handed to OpenSubdiv, refined uniformly to options.levels
std::unique_ptr<Far::TopologyRefiner> create_refiner(const Cage& cage,
                                                     const SubdivisionOptions& options,
                                                     const std::string& who,
                                                     const OsdMessageScope& osd_messages) {
  const int K = options.levels;
  const int nv = static_cast<int>(cage.vertex_count());
  std::vector<int> verts_per_face(cage.face_sizes.begin(), cage.face_sizes.end());
  std::vector<Far::Index> face_verts(cage.face_indices.begin(), cage.face_indices.end());
  std::vector<Far::Index> crease_pairs;
  std::vector<float> crease_weights;
  for (const auto& e : cage.creases) {
    if (e.sharpness <= 0.0) continue;
    crease_pairs.push_back(static_cast<Far::Index>(e.v0));
    crease_pairs.push_back(static_cast<Far::Index>(e.v1));
    crease_weights.push_back(static_cast<float>(std::min(e.sharpness, infinitely_sharp)));
  }
  std::vector<Far::Index> corner_verts;
  std::vector<float> corner_weights;
  for (const auto& v : cage.corners) {
    if (v.sharpness <= 0.0) continue;
    corner_verts.push_back(static_cast<Far::Index>(v.vertex));
    corner_weights.push_back(static_cast<float>(std::min(v.sharpness, infinitely_sharp)));
  }
  std::vector<std::vector<Far::Index>> fvar_indices(cage.face_varying.size());
  std::vector<Far::TopologyDescriptor::FVarChannel> fvar_channels(cage.face_varying.size());
  for (std::size_t c = 0; c < cage.face_varying.size(); ++c) {
    fvar_indices[c].assign(cage.face_varying[c].indices.begin(),
                           cage.face_varying[c].indices.end());
    fvar_channels[c].numValues = static_cast<int>(cage.face_varying[c].values.rows());
    fvar_channels[c].valueIndices = fvar_indices[c].data();
  }

  Far::TopologyDescriptor desc;
  desc.numVertices = nv;
  desc.numFaces = static_cast<int>(verts_per_face.size());
  desc.numVertsPerFace = verts_per_face.data();
  desc.vertIndicesPerFace = face_verts.data();
  desc.numCreases = static_cast<int>(crease_weights.size());
  desc.creaseVertexIndexPairs = crease_pairs.data();
  desc.creaseWeights = crease_weights.data();
  desc.numCorners = static_cast<int>(corner_weights.size());
  desc.cornerVertexIndices = corner_verts.data();
  desc.cornerWeights = corner_weights.data();
  desc.numFVarChannels = static_cast<int>(fvar_channels.size());
  desc.fvarChannels = fvar_channels.data();

  using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
  std::unique_ptr<Far::TopologyRefiner> refiner(
      Factory::Create(desc, Factory::Options(to_osd(options.scheme), to_osd(options))));
  if (!refiner)
    throw ProcessingError(
        who + ": OpenSubdiv rejected the topology (" +
        (osd_messages.messages().empty() ? std::string("no reason given") : osd_messages.joined()) +
        ")");
  Far::TopologyRefiner::UniformOptions uniform(K);
  uniform.orderVerticesFromFacesFirst = false;  // child vertices of vertices come first
  uniform.fullTopologyInLastLevel = true;       // edges are needed (limit masks, features)
  refiner->RefineUniform(uniform);
  return refiner;
}

// ---- cage edges (OpenSubdiv's numbering) and their sharpness; the level sizes
void record_cage_features(const Far::TopologyRefiner& refiner, int K, int nv,
                          SubdivisionResult& r) {
  for (int l = 0; l <= K; ++l) {
    const auto& lv = refiner.GetLevel(l);
    r.levels.push_back({static_cast<std::size_t>(lv.GetNumVertices()),
                        static_cast<std::size_t>(lv.GetNumEdges()),
                        static_cast<std::size_t>(lv.GetNumFaces())});
  }
  const auto& coarse = refiner.GetLevel(0);
  const int ne0 = coarse.GetNumEdges();
  r.cage_edges.resize(static_cast<std::size_t>(ne0));
  r.cage_edge_sharpness.resize(static_cast<std::size_t>(ne0));
  r.cage_edge_boundary.resize(static_cast<std::size_t>(ne0));
  for (int e = 0; e < ne0; ++e) {
    const auto ev = coarse.GetEdgeVertices(e);
    r.cage_edges[static_cast<std::size_t>(e)] = {to_u32(ev[0]), to_u32(ev[1])};
    r.cage_edge_sharpness[static_cast<std::size_t>(e)] = coarse.GetEdgeSharpness(e);
    r.cage_edge_boundary[static_cast<std::size_t>(e)] = coarse.IsEdgeBoundary(e) ? 1 : 0;
  }
  r.cage_vertex_sharpness.resize(static_cast<std::size_t>(nv));
  for (int v = 0; v < nv; ++v)
    r.cage_vertex_sharpness[static_cast<std::size_t>(v)] = coarse.GetVertexSharpness(v);
}

// What a fine edge comes from: a cage edge (kEdge) or the inside of a cage face (kFace).
enum : std::uint8_t { kEdge = 0, kFace = 1 };
struct EdgeOrigins {
  std::vector<std::uint8_t> kind;
  std::vector<std::uint32_t> index;
};

// ---- origins, tracked level by level through the parent -> child maps: the
// fine vertices' (into r) and the fine edges' (returned)
EdgeOrigins track_origins(const Far::TopologyRefiner& refiner, const Cage& cage,
                          const SubdivisionOptions& options, SubdivisionResult& r) {
  const int K = options.levels;
  const int nv = static_cast<int>(cage.vertex_count());
  const int ne0 = refiner.GetLevel(0).GetNumEdges();
  std::vector<FineOrigin> v_kind(static_cast<std::size_t>(nv), FineOrigin::cage_vertex);
  std::vector<std::uint32_t> v_index(static_cast<std::size_t>(nv));
  for (int i = 0; i < nv; ++i) v_index[static_cast<std::size_t>(i)] = static_cast<std::uint32_t>(i);
  std::vector<std::uint8_t> e_kind(static_cast<std::size_t>(ne0), kEdge);
  std::vector<std::uint32_t> e_index(static_cast<std::size_t>(ne0));
  for (int e = 0; e < ne0; ++e)
    e_index[static_cast<std::size_t>(e)] = static_cast<std::uint32_t>(e);
  std::vector<std::uint32_t> f_parent(cage.face_count());
  for (std::size_t f = 0; f < f_parent.size(); ++f) f_parent[f] = static_cast<std::uint32_t>(f);
  std::vector<std::uint32_t> control(static_cast<std::size_t>(nv));
  for (int i = 0; i < nv; ++i) control[static_cast<std::size_t>(i)] = static_cast<std::uint32_t>(i);

  const bool face_vertices = options.scheme != SubdivisionScheme::loop;
  for (int l = 0; l < K; ++l) {
    const auto& p = refiner.GetLevel(l);
    const auto& ch = refiner.GetLevel(l + 1);
    std::vector<FineOrigin> cv_kind(static_cast<std::size_t>(ch.GetNumVertices()),
                                    FineOrigin::cage_face);
    std::vector<std::uint32_t> cv_index(static_cast<std::size_t>(ch.GetNumVertices()), 0);
    std::vector<std::uint8_t> ce_kind(static_cast<std::size_t>(ch.GetNumEdges()), kFace);
    std::vector<std::uint32_t> ce_index(static_cast<std::size_t>(ch.GetNumEdges()), 0);
    std::vector<std::uint32_t> cf_parent(static_cast<std::size_t>(ch.GetNumFaces()), 0);
    for (int v = 0; v < p.GetNumVertices(); ++v) {
      const Far::Index c = p.GetVertexChildVertex(v);
      if (!Far::IndexIsValid(c)) continue;
      cv_kind[static_cast<std::size_t>(c)] = v_kind[static_cast<std::size_t>(v)];
      cv_index[static_cast<std::size_t>(c)] = v_index[static_cast<std::size_t>(v)];
    }
    for (auto& cv : control) cv = to_u32(p.GetVertexChildVertex(static_cast<Far::Index>(cv)));
    for (int f = 0; f < p.GetNumFaces(); ++f) {
      const std::uint32_t cf = f_parent[static_cast<std::size_t>(f)];
      // Loop's triangle split creates no face vertices (and sizes that table 0).
      const Far::Index c = face_vertices ? p.GetFaceChildVertex(f) : Far::INDEX_INVALID;
      if (Far::IndexIsValid(c)) {
        cv_kind[static_cast<std::size_t>(c)] = FineOrigin::cage_face;
        cv_index[static_cast<std::size_t>(c)] = cf;
      }
      for (Far::Index e : p.GetFaceChildEdges(f)) {
        if (!Far::IndexIsValid(e)) continue;
        ce_kind[static_cast<std::size_t>(e)] = kFace;
        ce_index[static_cast<std::size_t>(e)] = cf;
      }
      for (Far::Index cfi : p.GetFaceChildFaces(f))
        if (Far::IndexIsValid(cfi)) cf_parent[static_cast<std::size_t>(cfi)] = cf;
    }
    for (int e = 0; e < p.GetNumEdges(); ++e) {
      const std::uint8_t kind = e_kind[static_cast<std::size_t>(e)];
      const std::uint32_t index = e_index[static_cast<std::size_t>(e)];
      const Far::Index c = p.GetEdgeChildVertex(e);
      if (Far::IndexIsValid(c)) {
        cv_kind[static_cast<std::size_t>(c)] =
            kind == kEdge ? FineOrigin::cage_edge : FineOrigin::cage_face;
        cv_index[static_cast<std::size_t>(c)] = index;
      }
      for (Far::Index ce : p.GetEdgeChildEdges(e)) {
        if (!Far::IndexIsValid(ce)) continue;
        ce_kind[static_cast<std::size_t>(ce)] = kind;
        ce_index[static_cast<std::size_t>(ce)] = index;
      }
    }
    v_kind.swap(cv_kind);
    v_index.swap(cv_index);
    e_kind.swap(ce_kind);
    e_index.swap(ce_index);
    f_parent.swap(cf_parent);
  }
  r.vertex_origin = std::move(v_kind);
  r.vertex_origin_index = std::move(v_index);
  r.face_parent = std::move(f_parent);
  r.control_vertices = std::move(control);

  return {std::move(e_kind), std::move(e_index)};
}

// ---- fine topology: faces, edges (with their cage edges), creases, boundary vertices
void record_fine_topology(const Far::TopologyLevel& fine, const EdgeOrigins& origins,
                          SubdivisionResult& r) {
  const int nfine = fine.GetNumVertices();
  const std::vector<std::uint8_t>& e_kind = origins.kind;
  const std::vector<std::uint32_t>& e_index = origins.index;
  const int nf = fine.GetNumFaces();
  r.face_sizes.resize(static_cast<std::size_t>(nf));
  r.face_indices.reserve(static_cast<std::size_t>(fine.GetNumFaceVertices()));
  for (int f = 0; f < nf; ++f) {
    const auto fv = fine.GetFaceVertices(f);
    r.face_sizes[static_cast<std::size_t>(f)] = static_cast<std::uint32_t>(fv.size());
    for (Far::Index v : fv) r.face_indices.push_back(to_u32(v));
  }
  const int nfe = fine.GetNumEdges();
  r.edges.resize(static_cast<std::size_t>(nfe));
  r.edge_cage_edge.resize(static_cast<std::size_t>(nfe));
  for (int e = 0; e < nfe; ++e) {
    const auto ev = fine.GetEdgeVertices(e);
    r.edges[static_cast<std::size_t>(e)] = {to_u32(ev[0]), to_u32(ev[1])};
    const bool on_edge = e_kind[static_cast<std::size_t>(e)] == kEdge;
    const std::uint32_t ce = e_index[static_cast<std::size_t>(e)];
    r.edge_cage_edge[static_cast<std::size_t>(e)] = on_edge ? static_cast<std::int32_t>(ce) : -1;
    if (on_edge && r.cage_edge_sharpness[ce] > 0.0)
      r.crease_edges.push_back(static_cast<std::uint32_t>(e));
  }
  r.boundary_vertices.resize(static_cast<std::size_t>(nfine));
  for (int v = 0; v < nfine; ++v)
    r.boundary_vertices[static_cast<std::size_t>(v)] = fine.IsVertexBoundary(v) ? 1 : 0;
}

// ---- stencils: S is #fine by #cage
// The product of the per-level refinement matrices R_K ... R_1, each recorded
// from PrimvarRefiner's own weights (so creases, corners and boundary rules are
// OpenSubdiv's). Far::StencilTableFactory computes the same factorized
// stencils, but its StencilBuilder spent 3-4 s on a 5k-quad cage at level 3
// (allocation and copying); composing short sparse rows takes a fraction.
void build_stencils(const Far::TopologyRefiner* refiner,
                    const Far::PrimvarRefinerReal<double>& primvar, int K, int nv,
                    const std::string& who, const Progress& progress, SubdivisionResult& r) {
  const int nfine = refiner->GetLevel(K).GetNumVertices();
  r.S.resize(nfine, nv);
  if (K == 0) {
    r.S.setIdentity();
  } else {
    for (int l = 1; l <= K; ++l) {
      progress.check();
      LevelRows level;
      const auto nchild = static_cast<std::size_t>(refiner->GetLevel(l).GetNumVertices());
      level.begin.assign(nchild, 0);
      level.end.assign(nchild, 0);
      level.entries.reserve(nchild * 8);
      LevelRowsRef out{&level};
      primvar.Interpolate(l, IndexSources{}, out);
      if (level.interleaved)
        throw ProcessingError(who + ": unexpected OpenSubdiv refinement order at level " +
                              std::to_string(l));
      SparseMatrix R = to_sparse(level, refiner->GetLevel(l - 1).GetNumVertices());
      r.S = l == 1 ? R : compose(R, r.S);
      r.level_refinement.push_back(std::move(R));
      const auto& parent = refiner->GetLevel(l - 1);
      std::vector<std::uint32_t> child(static_cast<std::size_t>(parent.GetNumVertices()));
      for (int v = 0; v < parent.GetNumVertices(); ++v)
        child[static_cast<std::size_t>(v)] = to_u32(parent.GetVertexChildVertex(v));
      r.level_vertex_child.push_back(std::move(child));
    }
    if (r.S.rows() != nfine || r.S.cols() != nv)
      throw ProcessingError(who + ": OpenSubdiv's refinement weights do not match the fine level");
  }
}

// ---- face-varying channels, refined level by level (and their limit values)
void refine_face_varying(const Far::TopologyRefiner* refiner,
                         const Far::PrimvarRefinerReal<double>& primvar, const Cage& cage,
                         const SubdivisionOptions& options, SubdivisionResult& r) {
  const int K = options.levels;
  const auto& fine = refiner->GetLevel(K);
  const int nf = fine.GetNumFaces();
  for (std::size_t c = 0; c < cage.face_varying.size(); ++c) {
    const int channel = static_cast<int>(c);
    RowBuffer src = to_buffer(cage.face_varying[c].values);
    for (int l = 1; l <= K; ++l) {
      RowBuffer dst(static_cast<std::size_t>(refiner->GetLevel(l).GetNumFVarValues(channel)),
                    src.d);
      primvar.InterpolateFaceVarying(l, src, dst, channel);
      src = std::move(dst);
    }
    RefinedFaceVaryingChannel out;
    out.name = cage.face_varying[c].name;
    out.values = to_matrix(src);
    if (options.compute_limit) {
      RowBuffer lim(src.rows(), src.d);
      primvar.LimitFaceVarying(src, lim, channel);
      out.limit_values = to_matrix(lim);
    }
    out.indices.reserve(r.face_indices.size());
    for (int f = 0; f < nf; ++f)
      for (Far::Index v : fine.GetFaceFVarValues(f, channel)) out.indices.push_back(to_u32(v));
    r.face_varying.push_back(std::move(out));
  }
}

// Degenerate tangents (e.g. at some boundary corners): fall back to the
// area-weighted normals of the adjacent fine faces in the limit positions.
void fallback_limit_normals(SubdivisionResult& r, int nfine) {
  const int nf = static_cast<int>(r.face_sizes.size());
  std::vector<int> degenerate;
  for (int v = 0; v < nfine; ++v)
    if (r.limit_normals.row(v).squaredNorm() == 0.0) degenerate.push_back(v);
  if (!degenerate.empty()) {
    Eigen::MatrixXd acc = Eigen::MatrixXd::Zero(nfine, 3);
    std::size_t c0 = 0;
    for (int f = 0; f < nf; ++f) {
      const std::uint32_t n = r.face_sizes[static_cast<std::size_t>(f)];
      Eigen::Vector3d fn = Eigen::Vector3d::Zero();
      const Eigen::Vector3d p0 = r.limit_positions.row(r.face_indices[c0]).transpose();
      for (std::uint32_t i = 1; i + 1 < n; ++i) {
        const Eigen::Vector3d a = r.limit_positions.row(r.face_indices[c0 + i]).transpose() - p0;
        const Eigen::Vector3d b =
            r.limit_positions.row(r.face_indices[c0 + i + 1]).transpose() - p0;
        fn += a.cross(b);
      }
      for (std::uint32_t i = 0; i < n; ++i) acc.row(r.face_indices[c0 + i]) += fn.transpose();
      c0 += n;
    }
    for (int v : degenerate) {
      const double len = acc.row(v).norm();
      if (len > 0.0) r.limit_normals.row(v) = acc.row(v) / len;
    }
  }
}

// Semi-sharp features still present at the last level are treated as sharp by
// the limit masks: say so, since the true limit would be smoother there.
void warn_semi_sharp_left(const Far::TopologyLevel& fine, const std::string& who, int K,
                          SubdivisionResult& r) {
  const int nfine = fine.GetNumVertices();
  double max_left = 0.0;
  for (int e = 0; e < fine.GetNumEdges(); ++e)
    if (fine.IsEdgeSemiSharp(e))
      max_left = std::max(max_left, static_cast<double>(fine.GetEdgeSharpness(e)));
  for (int v = 0; v < nfine; ++v)
    if (fine.IsVertexSemiSharp(v))
      max_left = std::max(max_left, static_cast<double>(fine.GetVertexSharpness(v)));
  if (max_left > 0.0) {
    std::ostringstream msg;
    msg << who << ": semi-sharp creases keep sharpness " << max_left << " at level " << K
        << "; limit positions treat them as sharp there (use at least "
        << K + static_cast<int>(std::ceil(max_left)) << " levels for the exact limit)";
    r.warnings.push_back(msg.str());
  }
}

// ---- limit surface at the fine vertices: limit stencils, positions and normals
void compute_limit(const Far::TopologyRefiner* refiner,
                   const Far::PrimvarRefinerReal<double>& primvar, const Cage& cage,
                   const SubdivisionOptions& options, const std::string& who,
                   SubdivisionResult& r) {
  const int K = options.levels;
  const auto& fine = refiner->GetLevel(K);
  const int nfine = fine.GetNumVertices();
  if (K == 0 && options.scheme == SubdivisionScheme::catmark &&
      std::any_of(cage.face_sizes.begin(), cage.face_sizes.end(),
                  [](std::uint32_t n) { return n != 4; }))
    throw InvalidArgument(who +
                          ": Catmull-Clark limit positions of a cage with non-quad faces need "
                          "at least one level of refinement");
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(static_cast<std::size_t>(nfine) * 9);
  MaskRows rows{&triplets};
  primvar.Limit(IndexSources{}, rows);
  SparseMatrix limit_mask(nfine, nfine);
  limit_mask.setFromTriplets(triplets.begin(), triplets.end());
  r.limit_S = compose(limit_mask, r.S);
  r.limit_positions = r.limit_S * cage.positions;

  RowBuffer fine_pos = to_buffer(r.positions);
  RowBuffer lim_pos(static_cast<std::size_t>(nfine), 3), du(static_cast<std::size_t>(nfine), 3),
      dv(static_cast<std::size_t>(nfine), 3);
  primvar.Limit(fine_pos, lim_pos, du, dv);
  const Eigen::MatrixXd tu = to_matrix(du), tv = to_matrix(dv);
  r.limit_normals.resize(nfine, 3);
  for (int v = 0; v < nfine; ++v) {
    const Eigen::Vector3d a = tu.row(v).transpose(), b = tv.row(v).transpose();
    Eigen::Vector3d n = a.cross(b);
    const double len = n.norm();
    r.limit_normals.row(v) =
        len > 0.0 ? Eigen::RowVector3d(n.transpose() / len) : Eigen::RowVector3d::Zero();
  }
  fallback_limit_normals(r, nfine);
  warn_semi_sharp_left(fine, who, K, r);
}

}  // namespace

// ---------------------------------------------------------------- subdivide

SubdivisionResult subdivide(const Cage& cage, const SubdivisionOptions& options,
                            const Progress& progress) {
  validate(cage, options);
  const std::string who = cage_label(cage);
  const int K = options.levels;
  const int nv = static_cast<int>(cage.vertex_count());
  OsdMessageScope osd_messages;
  progress.report("subdivide: topology", 0.0);

  const std::unique_ptr<Far::TopologyRefiner> refiner =
      create_refiner(cage, options, who, osd_messages);
  progress.check();

  SubdivisionResult r;
  record_cage_features(*refiner, K, nv, r);
  const EdgeOrigins origins = track_origins(*refiner, cage, options, r);
  record_fine_topology(refiner->GetLevel(K), origins, r);
  progress.report("subdivide: stencils", 0.3);
  progress.check();

  Far::PrimvarRefinerReal<double> primvar(*refiner);
  build_stencils(refiner.get(), primvar, K, nv, who, progress, r);
  r.positions = r.S * cage.positions;
  progress.report("subdivide: attributes", 0.6);
  progress.check();

  refine_face_varying(refiner.get(), primvar, cage, options, r);
  if (options.compute_limit) compute_limit(refiner.get(), primvar, cage, options, who, r);

  // ---- triangles for output
  r.triangles = triangulate_faces(r.face_sizes, r.face_indices,
                                  options.compute_limit ? r.limit_positions : r.positions,
                                  options.quad_split, &r.triangle_corners);
  for (const auto& m : osd_messages.messages()) r.warnings.push_back(who + ": OpenSubdiv: " + m);
  progress.report("subdivide", 1.0);
  return r;
}

// ---------------------------------------------------------------- helpers

std::vector<std::uint32_t> triangulate_faces(const std::vector<std::uint32_t>& face_sizes,
                                             const std::vector<std::uint32_t>& face_indices,
                                             const Positions& positions, QuadSplit rule,
                                             std::vector<std::uint32_t>* corners) {
  std::vector<std::uint32_t> tris;
  std::size_t total = 0;
  for (std::uint32_t n : face_sizes) total += n >= 3 ? 3 * (n - 2) : 0;
  tris.reserve(total);
  if (corners) {
    corners->clear();
    corners->reserve(total);
  }
  const bool shortest = rule == QuadSplit::shortest_diagonal && positions.rows() > 0;
  auto split13 = [&](std::size_t c) {
    if (!shortest) return false;
    auto p = [&](std::size_t k) { return positions.row(face_indices[c + k]); };
    return (p(1) - p(3)).squaredNorm() < (p(0) - p(2)).squaredNorm();
  };
  detail::for_each_polygon_triangle(
      face_sizes, face_indices.size(), split13,
      [&](std::size_t, std::size_t c0, std::size_t c1, std::size_t c2) {
        for (std::size_t c : {c0, c1, c2}) {
          tris.push_back(face_indices[c]);
          if (corners) corners->push_back(static_cast<std::uint32_t>(c));
        }
      });
  return tris;
}

namespace {
std::string normalise_name(std::string s) {
  for (char& ch : s) {
    ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (ch == '_') ch = '-';
  }
  return s;
}
}  // namespace

SubdivisionScheme parse_subdivision_scheme(const std::string& name) {
  const std::string s = normalise_name(name);
  if (s == "loop") return SubdivisionScheme::loop;
  if (s == "catmark" || s == "catmull-clark" || s == "cc") return SubdivisionScheme::catmark;
  if (s == "bilinear") return SubdivisionScheme::bilinear;
  throw InvalidArgument("unknown subdivision scheme '" + name +
                        "' (expected loop, catmark or bilinear)");
}

BoundaryInterpolation parse_boundary_interpolation(const std::string& name) {
  const std::string s = normalise_name(name);
  if (s == "none") return BoundaryInterpolation::none;
  if (s == "edge-only") return BoundaryInterpolation::edge_only;
  if (s == "edge-and-corner") return BoundaryInterpolation::edge_and_corner;
  throw InvalidArgument("unknown boundary interpolation '" + name +
                        "' (expected none, edge-only or edge-and-corner)");
}

FVarInterpolation parse_fvar_interpolation(const std::string& name) {
  const std::string s = normalise_name(name);
  if (s == "none" || s == "smooth") return FVarInterpolation::none;
  if (s == "corners-only") return FVarInterpolation::corners_only;
  if (s == "corners-plus1") return FVarInterpolation::corners_plus1;
  if (s == "corners-plus2") return FVarInterpolation::corners_plus2;
  if (s == "boundaries") return FVarInterpolation::boundaries;
  if (s == "all" || s == "linear") return FVarInterpolation::all;
  throw InvalidArgument(
      "unknown face-varying interpolation '" + name +
      "' (expected none, corners-only, corners-plus1, corners-plus2, boundaries or all)");
}

}  // namespace fairmesh
