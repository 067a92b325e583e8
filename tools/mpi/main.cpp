// fairmesh-mpi: the global solve of `fairmesh denoise` and the plain fairing
// problem, distributed over MPI ranks with PETSc (docs/scale-out.md). The
// steps are in run.hpp; each runs under collective() (mpi_session.hpp), so
// every rank ends with the same exit code and rank 0 prints the one message.

#include <chrono>
#include <iostream>
#include <string>
#include <vector>

#include "mpi_session.hpp"
#include "run.hpp"

namespace {

using namespace fairmesh::mpi;

void run_mesh(const Session& s, RunState& st, int index) {
  collective(s, "prepare", [&] { prepare_mesh(s, st, index); });
  share_counts(s, st);
  if (st.faces == 0) return;
  communicating(s, "distribute", [&] {
    st.local = distribute_mesh(s, st.global, st.command.solve.partitioner, st.distributed_of,
                               st.partition);
  });
  if (s.root()) st.global = GlobalMesh{};  // the ranks hold the mesh now
  communicating(s, "noise", [&] { choose_settings(s, st); });
  collective(s, "rows", [&] { st.rows = build_local_rows(st.local, st.settings); });
  communicating(s, "solve", [&] {
    st.solve = SolveReport{};
    st.solved = solve_distributed(s, st.local, st.rows, st.command.solve, st.solve);
  });
  if (s.root() && !st.solve.converged)
    st.warnings.push_back("CG did not reach --rtol within --max-iterations (relative residual " +
                          std::to_string(st.solve.residual[0]) + ")");
  communicating(s, "gather", [&] { gather_positions(s, st, index); });
}

int run(const Session& s, const std::vector<std::string>& args) {
  const auto t0 = std::chrono::steady_clock::now();
  RunState st;
  collective(s, "parse", [&] { st.command = parse_command(args); });
  collective(s, "layout", [&] { read_layout(s, st); });
  share_ply_layout(s, st.ply);
  if (st.ply.usable != 0) read_ranges(s, st);
  collective(s, "read", [&] { read_input(s, st); });
  st.read_rss = peak_rss_bytes();
  share_counts(s, st);
  for (int m = 0; m < st.mesh_count; ++m) run_mesh(s, st, m);
  collective(s, "write", [&] { write_output(s, st); });
  st.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  communicating(s, "report", [&] { report_run(s, st); });
  return exit_ok;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  Session session(&argc, &argv);
  if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
    if (session.root()) std::cout << usage();
    return exit_ok;
  }
  try {
    return run(session, args);
  } catch (const RankFailure& e) {
    if (session.root()) std::cerr << "fairmesh-mpi: error: " << e.what() << "\n";
    return e.code();
  }
}
