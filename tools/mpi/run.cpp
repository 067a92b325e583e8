// The steps of a run (run.hpp).

#include "run.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "fairmesh/core/error.hpp"
#include "fairmesh/geometry/features.hpp"
#include "fairmesh/io/io.hpp"

namespace fairmesh::mpi {

namespace {

/// A rows x cols grid over [0, 1] x [0, rows/cols] with a smooth bump and
/// deterministic noise of 0.2 grid spacings along z (benchmark input).
void make_grid(int rows, int cols, GlobalMesh& g) {
  const double h = 1.0 / (cols - 1);
  g.V.resize(static_cast<Eigen::Index>(rows) * cols, 3);
  std::uint64_t state = 0x9e3779b97f4a7c15ULL;
  auto noise = [&state] {  // splitmix64 -> [-0.5, 0.5)
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return static_cast<double>((z ^ (z >> 31)) >> 11) / 9007199254740992.0 - 0.5;
  };
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double x = c * h, y = r * h;
      g.V.row(static_cast<Eigen::Index>(r) * cols + c) << x, y,
          0.1 * std::sin(6.0 * x) * std::cos(4.0 * y) + 0.2 * h * noise();
    }
  g.F.resize(2 * static_cast<Eigen::Index>(rows - 1) * (cols - 1), 3);
  Eigen::Index f = 0;
  for (int r = 0; r + 1 < rows; ++r)
    for (int c = 0; c + 1 < cols; ++c) {
      const int a = r * cols + c, b = a + 1, d = a + cols, e = d + 1;
      g.F.row(f++) << a, b, e;
      g.F.row(f++) << a, e, d;
    }
}

void detect(const ProblemSettings& o, GlobalMesh& g) {
  g.crease_edges.clear();
  g.corners.clear();
  g.crease_vertices.clear();
  if (!o.detect_features) return;
  Features feat = detect_features(g.V, g.F, o.feature_detection);
  g.crease_edges = std::move(feat.crease_edges);
  g.corners = std::move(feat.corners);
  g.crease_vertices = std::move(feat.crease_vertices);
}

}  // namespace

void read_layout(const Session& s, RunState& st) {
  const Command& c = st.command;
  if (!s.root() || c.grid_rows > 0 || c.root_read) return;
  if (c.output != "-") format_from_path(c.output);  // unknown extension: usage error first
  st.ply = read_ply_layout(c.input, st.ply_header);
}

void read_ranges(const Session& s, RunState& st) {
  PlyBlock block;
  collective(s, "read", [&] {
    block = read_ply_block(s, st.command.input, st.ply);
    st.read_bytes = static_cast<double>(block.positions.size() / 3 * st.ply.vertex_stride +
                                        block.indices.size() / 3 * 13);
  });
  bool triangles = false;
  communicating(s, "gather rows", [&] { triangles = gather_ply_blocks(s, st.ply, block); });
  if (!triangles) {
    st.ply.usable = 0;
    return;
  }
  collective(s, "read", [&] {
    if (s.root())
      st.scene = make_ply_scene(st.command.input, st.ply_header, st.ply, std::move(block));
  });
}

void read_input(const Session& s, RunState& st) {
  const Command& c = st.command;
  if (!s.root()) return;
  if (c.grid_rows > 0) {
    if (c.output != "-")
      throw InvalidArgument(c.input + ": a generated grid can only be solved (OUT must be -)");
    st.mesh_count = 1;
    return;
  }
  if (c.output != "-") format_from_path(c.output);  // unknown extension: usage error first
  if (st.ply.usable == 0) st.scene = read_scene(c.input);
  st.mesh_count = static_cast<int>(st.scene.meshes.size());
  for (const auto& w : st.scene.warnings) st.warnings.push_back(w);
}

void prepare_mesh(const Session& s, RunState& st, int index) {
  if (!s.root()) return;
  const Command& c = st.command;
  if (c.grid_rows > 0) {
    make_grid(c.grid_rows, c.grid_cols, st.global);
  } else {
    Mesh& mesh = st.scene.meshes[static_cast<std::size_t>(index)];
    const std::string where = c.input + ": mesh '" + mesh.name + "'";
    try {
      st.welded = weld(mesh);
    } catch (const Error& e) {
      throw InputError(where + ": " + e.what());
    }
    st.global.V = positions(st.welded.mesh);
    st.global.F = triangles(st.welded.mesh);
    if (st.global.F.rows() == 0) st.warnings.push_back(where + ": no triangles, left as it is");
  }
  if (st.global.F.rows() > 0) detect(st.command.problem, st.global);
  st.faces = static_cast<int>(st.global.F.rows());
  st.vertices = static_cast<int>(st.global.V.rows());
}

void share_counts(const Session& s, RunState& st) {
  int counts[3] = {st.mesh_count, st.vertices, st.faces};
  MPI_Bcast(counts, 3, MPI_INT, 0, s.comm());
  st.mesh_count = counts[0];
  st.vertices = counts[1];
  st.faces = counts[2];
}

void choose_settings(const Session& s, RunState& st) {
  st.settings = st.command.problem;
  const ProblemSettings& p = st.settings;
  if (p.verb != Verb::denoise || !p.adaptive_lambda || p.lambda_given || st.local.any_creases)
    return;
  st.noise = estimate_noise_distributed(s, st.local);
  st.settings.lambda = adaptive_lambda(st.noise, p.strength, st.vertices);
}

void gather_positions(const Session& s, RunState& st, int index) {
  std::vector<double> mine(static_cast<std::size_t>(3 * st.local.owned()));
  for (int v = 0; v < st.local.owned(); ++v)
    for (int k = 0; k < 3; ++k) mine[static_cast<std::size_t>(3 * v + k)] = st.solved(v, k);
  std::vector<int> counts(static_cast<std::size_t>(s.size())), displs(counts.size());
  const int n3 = static_cast<int>(mine.size());
  MPI_Gather(&n3, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, s.comm());
  for (std::size_t r = 1; r < counts.size(); ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<double> all(s.root() ? static_cast<std::size_t>(3 * st.vertices) : 0);
  MPI_Gatherv(mine.data(), n3, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE, 0,
              s.comm());
  if (!s.root() || st.command.grid_rows > 0) return;
  Positions X(st.vertices, 3);
  for (int v = 0; v < st.vertices; ++v)
    for (int k = 0; k < 3; ++k)
      X(v, k) =
          all[static_cast<std::size_t>(3 * st.distributed_of[static_cast<std::size_t>(v)] + k)];
  set_positions(st.welded.mesh, X);
  Mesh& mesh = st.scene.meshes[static_cast<std::size_t>(index)];
  unweld_positions(st.welded, mesh);
  for (const auto& p : mesh.primitives)
    if (p.find("NORMAL") || !p.targets.empty()) {
      st.warnings.push_back(st.command.input + ": mesh '" + mesh.name +
                            "': NORMAL streams and morph targets are not updated by fairmesh-mpi");
      break;
    }
}

void write_output(const Session& s, RunState& st) {
  if (!s.root() || st.command.output == "-") return;
  write_scene(st.scene, st.command.output);
}

namespace {

/// What every rank contributes to the report.
struct RankRow {
  int owned, ghosts, faces, ghost_columns;
  double rss, read_bytes, read_rss;
};

/// Sums of the owned-vertex counts (boundary, crease, corner, pinned) and every
/// rank's row, on rank 0.
void gather_rank_rows(const Session& s, const RunState& st, std::array<int, 4>& sums,
                      std::vector<RankRow>& all) {
  const RankRow mine{st.local.owned(),
                     st.local.ghosts(),
                     static_cast<int>(st.local.F.rows()),
                     st.solve.ghost_columns,
                     peak_rss_bytes(),
                     st.read_bytes,
                     st.read_rss};
  const std::array<int, 4> counts = {st.rows.boundary_vertices, st.rows.crease_vertices,
                                     st.rows.corners, static_cast<int>(st.rows.pinned.size())};
  MPI_Reduce(counts.data(), sums.data(), 4, MPI_INT, MPI_SUM, 0, s.comm());
  all.resize(static_cast<std::size_t>(s.size()));
  MPI_Gather(&mine, sizeof(RankRow), MPI_BYTE, all.data(), sizeof(RankRow), MPI_BYTE, 0, s.comm());
}

nlohmann::json report_json(const Session& s, const RunState& st, const std::array<int, 4>& sums,
                           const std::vector<RankRow>& all) {
  const SolveReport& r = st.solve;
  const int its = r.iterations[0] + r.iterations[1] + r.iterations[2];
  nlohmann::json j = {{"ranks", s.size()},
                      {"vertices", st.vertices},
                      {"faces", st.faces},
                      {"rows", r.rows},
                      {"lambda", st.settings.lambda},
                      {"noise_sigma", st.noise.sigma},
                      {"signal_umbrella", st.noise.signal},
                      {"boundary_vertices", sums[0]},
                      {"crease_vertices", sums[1]},
                      {"corners", sums[2]},
                      {"pinned_vertices", sums[3]},
                      {"normal_nonzeros", r.normal_nonzeros},
                      {"input_read", st.ply.usable != 0 ? "byte_ranges" : "rank0"},
                      {"partitioner", st.partition.partitioner},
                      {"edge_cut", st.partition.edge_cut},
                      {"preconditioner", r.preconditioner},
                      {"operator", r.operator_kind},
                      {"iterations", r.iterations},
                      {"relative_residual", r.residual},
                      {"converged", r.converged},
                      {"warnings", st.warnings}};
  j["seconds"] = {{"assembly", r.assembly_seconds},
                  {"normal_equations", r.normal_seconds},
                  {"preconditioner_setup", r.setup_seconds},
                  {"solve", r.solve_seconds},
                  {"per_iteration", its > 0 ? r.solve_seconds / its : 0.0},
                  {"total", st.total_seconds}};
  for (const auto& a : all)
    j["per_rank"].push_back({{"owned", a.owned},
                             {"ghosts", a.ghosts},
                             {"faces", a.faces},
                             {"ghost_columns", a.ghost_columns},
                             {"peak_rss_bytes", a.rss},
                             {"peak_rss_after_read_bytes", a.read_rss},
                             {"input_bytes_read", static_cast<std::int64_t>(a.read_bytes)}});
  return j;
}

}  // namespace

void report_run(const Session& s, RunState& st) {
  std::array<int, 4> sums{};
  std::vector<RankRow> all;
  gather_rank_rows(s, st, sums, all);
  if (!s.root()) return;
  if (!st.command.report.empty()) {
    std::ofstream f(st.command.report);
    f << report_json(s, st, sums, all).dump(2) << "\n";
    if (!f) throw OutputError(st.command.report + ": cannot write the report");
  }
  if (st.command.quiet) return;
  const SolveReport& r = st.solve;
  for (const auto& w : st.warnings) std::cerr << "fairmesh-mpi: warning: " << w << "\n";
  std::cerr << "fairmesh-mpi: " << st.vertices << " vertices on " << s.size() << " ranks ("
            << st.partition.partitioner << "), CG+" << r.preconditioner << " iterations "
            << r.iterations[0] << "/" << r.iterations[1] << "/" << r.iterations[2] << ", "
            << st.total_seconds << " s\n";
}

}  // namespace fairmesh::mpi
