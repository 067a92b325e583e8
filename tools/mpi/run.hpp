#pragma once
// The steps of one fairmesh-mpi run, in order (main.cpp wraps each in
// collective(), so that a failure on any rank ends every rank with one code):
//
//   read_layout       rank 0: a binary PLY's layout; read_ranges: each rank
//                     reads its byte range, rank 0 gathers (ply_ranges.hpp)
//   read_input        rank 0: the scene (read_scene), or a generated grid
//   prepare_mesh      rank 0: weld one mesh, detect its features (the library's
//                     weld() and detect_features(), as `fairmesh denoise` does)
//   distribute_mesh   partition + scatter (local_mesh.hpp)
//   build_local_rows  each rank its rows (local_rows.hpp)
//   solve_distributed PETSc CG (distributed_solve.hpp)
//   gather_positions  rank 0: the solved positions back into the mesh
//   write_output      rank 0: write_scene (temporary file + rename)

#include <string>
#include <vector>

#include "distributed_solve.hpp"
#include "fairmesh/scene/scene.hpp"
#include "fairmesh/scene/weld.hpp"
#include "local_mesh.hpp"
#include "noise_estimate.hpp"
#include "options.hpp"
#include "ply_ranges.hpp"

namespace fairmesh::mpi {

/// What rank 0 holds between the steps, and the run's measures.
struct RunState {
  Command command;
  PlyLayout ply;                        ///< binary PLY read by byte ranges (usable != 0)
  std::vector<std::string> ply_header;  ///< rank 0: its header lines
  Scene scene;                          ///< rank 0
  int mesh_count = 0;                   ///< meshes to process (all ranks)
  WeldedMesh welded;                    ///< rank 0: the current mesh
  GlobalMesh global;                    ///< rank 0: the current mesh as arrays + features
  std::vector<int> distributed_of;      ///< rank 0: welded vertex -> distributed index
  LocalMesh local;
  ProblemSettings settings;  ///< the current mesh's (adaptive lambda applied)
  NoiseEstimate noise;       ///< denoise with the adaptive lambda
  LocalRows rows;
  Positions solved;  ///< this rank's owned positions
  PartitionReport partition;
  SolveReport solve;
  std::vector<std::string> warnings;  ///< rank 0
  int vertices = 0, faces = 0;        ///< of the current mesh (all ranks)
  double read_bytes = 0;              ///< bytes of the input this rank read by range
  double read_rss = 0;                ///< peak resident bytes once the input was read
  double total_seconds = 0;
};

/// Rank 0 only: the layout of a binary PLY input that every rank can read by
/// byte range (ply_ranges.hpp); then share_ply_layout() tells every rank.
void read_layout(const Session& s, RunState& st);
/// Every rank its byte range of the PLY file, gathered into rank 0's scene
/// (collective; st.ply.usable becomes 0 when the file is not for this path).
void read_ranges(const Session& s, RunState& st);
/// Rank 0 only (no communication): the scene (read_scene unless read_ranges
/// read it); then share_counts() tells every rank.
void read_input(const Session& s, RunState& st);
/// Rank 0 only: welds mesh `index` and detects its features.
void prepare_mesh(const Session& s, RunState& st, int index);
/// Broadcasts rank 0's mesh count, or the current mesh's vertex and face counts.
void share_counts(const Session& s, RunState& st);
/// The mesh's problem settings: the command's, with denoise's adaptive lambda
/// (collective: the distributed noise estimate) when it applies.
void choose_settings(const Session& s, RunState& st);
void gather_positions(const Session& s, RunState& st, int index);
void write_output(const Session& s, RunState& st);
/// Rank 0: the JSON report (Command::report) and the log lines.
void report_run(const Session& s, RunState& st);

}  // namespace fairmesh::mpi
