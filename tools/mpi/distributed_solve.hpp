#pragma once
// The distributed solve of the normal equations (A^T A) X = A^T b with PETSc.
//
//   assemble   A as MATMPIAIJ (each rank its rows, columns = distributed
//              vertex indices) and b (three vectors, one per coordinate)
//   normal     N = A^T A by MatTransposeMatMult (PETSc moves the ghost rows),
//              rhs = A^T b; pins eliminated: rhs -= N x_P, then the pinned rows
//              and columns of N become identity rows with the pin as target.
//              Or matrix-free (--matrix-free): a MATSHELL applying
//              P_F A^T A P_F + P_P through A p and A^T q (two ghost exchanges of
//              A's one-ring columns per product, no A^T A stored), with its
//              diagonal for Jacobi
//   solve      per coordinate: CG on N d = rhs - N x0 (the displacement from
//              the input positions x0; the stopping test is relative to the
//              input's residual), preconditioned by Jacobi or GAMG, set up once

#include <array>
#include <string>
#include <vector>

#include "local_mesh.hpp"
#include "local_rows.hpp"
#include "mpi_session.hpp"
#include "options.hpp"

namespace fairmesh::mpi {

struct SolveReport {
  long long rows = 0;                ///< rows of A (all ranks)
  long long normal_nonzeros = 0;     ///< non-zeros of N (all ranks)
  std::array<int, 3> iterations{};   ///< CG iterations per coordinate
  std::array<double, 3> residual{};  ///< final ||r|| / ||r0|| per coordinate
  bool converged = true;
  std::string operator_kind;  ///< "assembled" (A^T A) or "shell" (matrix-free)
  /// Off-process columns of this rank's rows of N (assembled: the values it
  /// receives in every product N p, one CG iteration), or of A (shell: received
  /// by A p and sent back by A^T q).
  int ghost_columns = 0;
  double assembly_seconds = 0, normal_seconds = 0, setup_seconds = 0, solve_seconds = 0;
  std::string preconditioner;
};

/// Solves for the owned vertices' positions (#owned by 3, in distributed
/// order). Collective. Releases the rows once they are in A (keeps the pins).
Positions solve_distributed(const Session& session, const LocalMesh& mesh, LocalRows& rows,
                            const SolveSettings& settings, SolveReport& report);

}  // namespace fairmesh::mpi
