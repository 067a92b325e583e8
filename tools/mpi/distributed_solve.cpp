// The distributed solve (distributed_solve.hpp).

#include "distributed_solve.hpp"

#include <petscksp.h>

#include <chrono>
#include <cmath>

#include "fairmesh/core/error.hpp"

namespace fairmesh::mpi {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// A (MATMPIAIJ, preallocated exactly) from the rows.
Mat assemble_rows(const Session& s, const LocalMesh& m, const LocalRows& r) {
  const int nr = r.rows();
  std::vector<PetscInt> d_nnz(static_cast<std::size_t>(nr)), o_nnz(d_nnz.size());
  for (int i = 0; i < nr; ++i)
    for (int k = r.outer[static_cast<std::size_t>(i)]; k < r.outer[static_cast<std::size_t>(i) + 1];
         ++k) {
      const int c = r.cols[static_cast<std::size_t>(k)];
      ++(c >= m.begin && c < m.end ? d_nnz : o_nnz)[static_cast<std::size_t>(i)];
    }
  Mat A;
  check_petsc(MatCreateAIJ(s.comm(), nr, m.owned(), PETSC_DETERMINE, m.global_vertices, 0,
                           d_nnz.data(), 0, o_nnz.data(), &A),
              "MatCreateAIJ");
  PetscInt first = 0;
  MatGetOwnershipRange(A, &first, nullptr);
  for (int i = 0; i < nr; ++i) {
    const int b = r.outer[static_cast<std::size_t>(i)],
              e = r.outer[static_cast<std::size_t>(i) + 1];
    std::vector<PetscInt> cols(r.cols.begin() + b, r.cols.begin() + e);
    const PetscInt row = first + i;
    check_petsc(MatSetValues(A, 1, &row, e - b, cols.data(), r.values.data() + b, INSERT_VALUES),
                "MatSetValues");
  }
  check_petsc(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
  check_petsc(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
  return A;
}

/// A vector with this rank's `values` (stride 3, component k) in `like`'s layout.
Vec component(Vec like, const std::vector<double>& values, int k) {
  Vec v;
  VecDuplicate(like, &v);
  PetscScalar* a = nullptr;
  PetscInt n = 0;
  VecGetLocalSize(v, &n);
  VecGetArray(v, &a);
  for (PetscInt i = 0; i < n; ++i) a[i] = values[static_cast<std::size_t>(3 * i + k)];
  VecRestoreArray(v, &a);
  return v;
}

/// Pins: rhs -= N x_P, then identity rows and columns with the pin targets.
void eliminate_pins(Mat N, const LocalRows& r, std::array<Vec, 3>& rhs) {
  const auto np = static_cast<PetscInt>(r.pinned.size());
  std::vector<PetscInt> pins(r.pinned.begin(), r.pinned.end());
  for (int k = 0; k < 3; ++k) {
    Vec xp, t;
    VecDuplicate(rhs[static_cast<std::size_t>(k)], &xp);
    VecDuplicate(xp, &t);
    VecSet(xp, 0.0);
    for (PetscInt j = 0; j < np; ++j)
      VecSetValue(xp, pins[static_cast<std::size_t>(j)],
                  r.pin_targets[static_cast<std::size_t>(3 * j + k)], INSERT_VALUES);
    VecAssemblyBegin(xp);
    VecAssemblyEnd(xp);
    MatMult(N, xp, t);
    VecAXPY(rhs[static_cast<std::size_t>(k)], -1.0, t);
    for (PetscInt j = 0; j < np; ++j)
      VecSetValue(rhs[static_cast<std::size_t>(k)], pins[static_cast<std::size_t>(j)],
                  r.pin_targets[static_cast<std::size_t>(3 * j + k)], INSERT_VALUES);
    VecAssemblyBegin(rhs[static_cast<std::size_t>(k)]);
    VecAssemblyEnd(rhs[static_cast<std::size_t>(k)]);
    VecDestroy(&xp);
    VecDestroy(&t);
  }
  check_petsc(MatZeroRowsColumns(N, np, pins.data(), 1.0, nullptr, nullptr), "MatZeroRowsColumns");
}

KSP make_solver(const Session& s, Mat N, const SolveSettings& o, SolveReport& rep) {
  KSP ksp;
  check_petsc(KSPCreate(s.comm(), &ksp), "KSPCreate");
  KSPSetOperators(ksp, N, N);
  KSPSetType(ksp, KSPCG);
  KSPSetNormType(ksp, KSP_NORM_UNPRECONDITIONED);
  PC pc;
  KSPGetPC(ksp, &pc);
  PCSetType(pc, o.pc == Preconditioner::gamg ? PCGAMG : PCJACOBI);
  rep.preconditioner = o.pc == Preconditioner::gamg ? "gamg" : "jacobi";
  if (o.fixed_iterations > 0)
    KSPSetTolerances(ksp, 1e-300, 0.0, PETSC_DEFAULT, o.fixed_iterations);
  else
    KSPSetTolerances(ksp, o.rtol, 0.0, PETSC_DEFAULT, o.max_iterations);
  const auto t0 = Clock::now();
  check_petsc(KSPSetUp(ksp), "KSPSetUp (preconditioner)");
  rep.setup_seconds = since(t0);
  return ksp;
}

/// Solves N d = rhs - N x0 for one coordinate; returns x0 + d.
Vec solve_coordinate(KSP ksp, Mat N, Vec rhs, Vec x0, const SolveSettings& o, SolveReport& rep,
                     int k) {
  Vec r, d;
  VecDuplicate(rhs, &r);
  VecDuplicate(rhs, &d);
  MatMult(N, x0, r);
  VecAYPX(r, -1.0, rhs);  // r = rhs - N x0
  PetscReal r0 = 0;
  VecNorm(r, NORM_2, &r0);
  VecSet(d, 0.0);
  if (r0 > 0) check_petsc(KSPSolve(ksp, r, d), "KSPSolve");
  PetscInt its = 0;
  KSPGetIterationNumber(ksp, &its);
  KSPConvergedReason reason;
  KSPGetConvergedReason(ksp, &reason);
  PetscReal rn = 0;
  KSPGetResidualNorm(ksp, &rn);
  rep.iterations[static_cast<std::size_t>(k)] = r0 > 0 ? static_cast<int>(its) : 0;
  rep.residual[static_cast<std::size_t>(k)] = r0 > 0 ? rn / r0 : 0.0;
  if (r0 > 0 && reason < 0 && o.fixed_iterations == 0) rep.converged = false;
  VecAXPY(d, 1.0, x0);
  VecDestroy(&r);
  return d;
}

/// The matrix-free operator M x = P_F A^T A P_F x + P_P x (P_F, P_P: the
/// free and pinned masks): the same eliminated system as the assembled N.
struct ShellOperator {
  Mat A = nullptr;
  Vec free = nullptr;      ///< 1 on free, 0 on pinned vertices (column layout)
  Vec diagonal = nullptr;  ///< diag(A^T A) (column layout)
  Vec t = nullptr, u = nullptr;
};

PetscErrorCode shell_mult(Mat M, Vec x, Vec y) {
  ShellOperator* op = nullptr;
  PetscCall(MatShellGetContext(M, &op));
  PetscCall(VecPointwiseMult(op->t, op->free, x));
  PetscCall(MatMult(op->A, op->t, op->u));
  PetscCall(MatMultTranspose(op->A, op->u, y));
  PetscCall(VecPointwiseMult(y, op->free, y));
  PetscCall(VecAXPY(op->t, -1.0, x));  // t = -(pinned part of x)
  PetscCall(VecAXPY(y, -1.0, op->t));
  return 0;
}

PetscErrorCode shell_diagonal(Mat M, Vec d) {
  ShellOperator* op = nullptr;
  PetscCall(MatShellGetContext(M, &op));
  PetscCall(VecPointwiseMult(d, op->free, op->diagonal));
  PetscCall(VecCopy(op->free, op->t));
  PetscCall(VecShift(op->t, -1.0));  // t = -(pinned mask)
  PetscCall(VecAXPY(d, -1.0, op->t));
  return 0;
}

/// diag(A^T A): each rank adds the squares of its rows' coefficients to their
/// columns (VecAssembly moves the off-process sums).
Vec normal_diagonal(Vec like, const LocalRows& r) {
  Vec d;
  VecDuplicate(like, &d);
  VecSet(d, 0.0);
  for (std::size_t k = 0; k < r.cols.size(); ++k)
    VecSetValue(d, r.cols[k], r.values[k] * r.values[k], ADD_VALUES);
  VecAssemblyBegin(d);
  VecAssemblyEnd(d);
  return d;
}

/// Pins for the shell operator: rhs -= A^T A x_P, rhs = x_P at the pins.
void eliminate_pins_shell(const ShellOperator& op, const LocalRows& r, std::array<Vec, 3>& rhs) {
  for (int k = 0; k < 3; ++k) {
    Vec xp;
    VecDuplicate(op.t, &xp);
    VecSet(xp, 0.0);
    for (std::size_t j = 0; j < r.pinned.size(); ++j)
      VecSetValue(xp, r.pinned[j], r.pin_targets[3 * j + static_cast<std::size_t>(k)],
                  INSERT_VALUES);
    VecAssemblyBegin(xp);
    VecAssemblyEnd(xp);
    MatMult(op.A, xp, op.u);
    MatMultTranspose(op.A, op.u, op.t);
    Vec& b = rhs[static_cast<std::size_t>(k)];
    VecAXPY(b, -1.0, op.t);
    VecPointwiseMult(b, op.free, b);
    VecAXPY(b, 1.0, xp);
    VecDestroy(&xp);
  }
}

ShellOperator make_shell(Mat A, Vec col, Vec row, const LocalRows& r) {
  ShellOperator op;
  op.A = A;
  VecDuplicate(col, &op.free);
  VecSet(op.free, 1.0);
  for (int p : r.pinned) VecSetValue(op.free, p, 0.0, INSERT_VALUES);
  VecAssemblyBegin(op.free);
  VecAssemblyEnd(op.free);
  op.diagonal = normal_diagonal(col, r);
  VecDuplicate(col, &op.t);
  VecDuplicate(row, &op.u);
  return op;
}

void destroy_shell(ShellOperator& op) {
  MatDestroy(&op.A);
  VecDestroy(&op.free);
  VecDestroy(&op.diagonal);
  VecDestroy(&op.t);
  VecDestroy(&op.u);
}

/// Off-process columns of an MPIAIJ matrix's local rows (0 on one rank).
int ghost_columns(const Session& s, Mat M) {
  if (s.size() == 1) return 0;
  Mat Ad, Ao;
  const PetscInt* colmap = nullptr;
  MatMPIAIJGetSeqAIJ(M, &Ad, &Ao, &colmap);
  PetscInt cols = 0;
  MatGetSize(Ao, nullptr, &cols);
  return static_cast<int>(cols);
}

/// The three right-hand sides A^T b, the input positions x0 and A.
struct System {
  Mat A = nullptr;
  Vec col = nullptr, row = nullptr;
  std::array<Vec, 3> rhs{}, x0{};
};

System assemble_system(const Session& s, const LocalMesh& m, const LocalRows& r, SolveReport& rep) {
  System sys;
  sys.A = assemble_rows(s, m, r);
  MatCreateVecs(sys.A, &sys.col, &sys.row);
  std::vector<double> reference(static_cast<std::size_t>(3 * m.owned()));
  for (int v = 0; v < m.owned(); ++v)
    for (int k = 0; k < 3; ++k) reference[static_cast<std::size_t>(3 * v + k)] = m.V(v, k);
  for (int k = 0; k < 3; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    Vec b = component(sys.row, r.targets, k);
    sys.x0[uk] = component(sys.col, reference, k);
    VecDuplicate(sys.col, &sys.rhs[uk]);
    MatMultTranspose(sys.A, b, sys.rhs[uk]);
    VecDestroy(&b);
  }
  PetscInt rows_total = 0;
  MatGetSize(sys.A, &rows_total, nullptr);
  rep.rows = rows_total;
  return sys;
}

/// The eliminated normal operator: N = A^T A assembled (A is freed), or the
/// shell over A (`shell` receives its state).
Mat normal_operator(const Session& s, System& sys, const LocalRows& r, const SolveSettings& o,
                    ShellOperator& shell, SolveReport& rep) {
  Mat N;
  if (o.matrix_free) {
    rep.ghost_columns = ghost_columns(s, sys.A);
    shell = make_shell(sys.A, sys.col, sys.row, r);
    sys.A = nullptr;
    eliminate_pins_shell(shell, r, sys.rhs);
    PetscInt n = 0, nl = 0;
    VecGetSize(sys.col, &n);
    VecGetLocalSize(sys.col, &nl);
    check_petsc(MatCreateShell(s.comm(), nl, nl, n, n, &shell, &N), "MatCreateShell");
    MatShellSetOperation(N, MATOP_MULT, reinterpret_cast<void (*)(void)>(shell_mult));
    MatShellSetOperation(N, MATOP_GET_DIAGONAL, reinterpret_cast<void (*)(void)>(shell_diagonal));
    return N;
  }
  check_petsc(MatTransposeMatMult(sys.A, sys.A, MAT_INITIAL_MATRIX, PETSC_DEFAULT, &N),
              "MatTransposeMatMult");
  MatDestroy(&sys.A);
  eliminate_pins(N, r, sys.rhs);
  MatInfo info;
  MatGetInfo(N, MAT_GLOBAL_SUM, &info);
  rep.normal_nonzeros = static_cast<long long>(info.nz_used);
  rep.ghost_columns = ghost_columns(s, N);
  return N;
}

}  // namespace

Positions solve_distributed(const Session& s, const LocalMesh& m, LocalRows& r,
                            const SolveSettings& o, SolveReport& rep) {
  auto t0 = Clock::now();
  System sys = assemble_system(s, m, r, rep);
  rep.assembly_seconds = since(t0);
  t0 = Clock::now();
  ShellOperator shell;
  Mat N = normal_operator(s, sys, r, o, shell, rep);
  rep.operator_kind = o.matrix_free ? "shell" : "assembled";
  // the rows are in A (or N) now; only the pins are needed further
  r.release_rows();
  rep.normal_seconds = since(t0);
  KSP ksp = make_solver(s, N, o, rep);
  t0 = Clock::now();
  Positions X(m.owned(), 3);
  for (int k = 0; k < 3; ++k) {
    const auto uk = static_cast<std::size_t>(k);
    Vec x = solve_coordinate(ksp, N, sys.rhs[uk], sys.x0[uk], o, rep, k);
    const PetscScalar* a = nullptr;
    VecGetArrayRead(x, &a);
    for (int v = 0; v < m.owned(); ++v) X(v, k) = a[v];
    VecRestoreArrayRead(x, &a);
    VecDestroy(&x);
    VecDestroy(&sys.rhs[uk]);
    VecDestroy(&sys.x0[uk]);
  }
  rep.solve_seconds = since(t0);
  KSPDestroy(&ksp);
  MatDestroy(&N);
  if (o.matrix_free) destroy_shell(shell);
  VecDestroy(&sys.col);
  VecDestroy(&sys.row);
  return X;
}

}  // namespace fairmesh::mpi
