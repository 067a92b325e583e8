/* c_api_example: the fairmesh C API from plain C.
 *
 * Builds a unit icosphere in code, adds radial noise, and
 *   1. fairs it with the factor-once optimizer (uniform Laplacian + face
 *      barycenter rows), printing how far it is from the clean sphere;
 *   2. starts an interactive-style session: pins three handle vertices and
 *      re-solves for several dragged handle positions without refactoring;
 *   3. lists the registered stages and their options, and runs denoise
 *      (defaults) through fm_run_stage when this build has it;
 *   4. simplifies the mesh to a quarter of its faces and improves the
 *      triangles against the mesh before simplification with the typed call
 *      fm_simplify_improve (options structs with their defaults, then set).
 *
 * Reads no files. Build: cc c_api_example.c $(pkg-config --cflags --libs fairmesh) -lm */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fairmesh/fairmesh.h"

#define CALL(expr)                                                             \
  do {                                                                         \
    fm_status status_ = (expr);                                                \
    if (status_ != FM_OK) {                                                    \
      fprintf(stderr, "%s failed: %s: %s\n", #expr, fm_status_string(status_), \
              fm_last_error_message());                                        \
      exit(1);                                                                 \
    }                                                                          \
  } while (0)

/* An icosphere: 12 vertices / 20 faces, each level splits every triangle in 4. */
static size_t icosphere(int levels, double** V_out, uint32_t** F_out, size_t* face_count) {
  const double t = (1.0 + sqrt(5.0)) / 2.0;
  const double base_v[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  const uint32_t base_f[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                  {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                  {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                  {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  size_t nv = 12, nf = 20, max_v = 12, max_f = 20, i;
  double* V;
  uint32_t* F;
  int l;
  for (l = 0; l < levels; ++l) {
    max_v += max_f * 3 / 2;
    max_f *= 4;
  }
  V = malloc(max_v * 3 * sizeof *V);
  F = malloc(max_f * 3 * sizeof *F);
  for (i = 0; i < 12; ++i) {
    const double* p = base_v[i];
    const double n = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    V[3 * i] = p[0] / n, V[3 * i + 1] = p[1] / n, V[3 * i + 2] = p[2] / n;
  }
  memcpy(F, base_f, sizeof base_f);
  for (l = 0; l < levels; ++l) {
    /* midpoint of edge (a, b): looked up in a per-level edge list (fine at this size) */
    uint32_t* edge = malloc(nf * 3 * 3 * sizeof *edge); /* a, b, midpoint */
    uint32_t* G = malloc(nf * 12 * sizeof *G);
    size_t edges = 0, f;
    for (f = 0; f < nf; ++f) {
      uint32_t c[3], m[3];
      int k;
      memcpy(c, F + 3 * f, sizeof c);
      for (k = 0; k < 3; ++k) {
        const uint32_t a = c[k] < c[(k + 1) % 3] ? c[k] : c[(k + 1) % 3];
        const uint32_t b = c[k] < c[(k + 1) % 3] ? c[(k + 1) % 3] : c[k];
        size_t e;
        for (e = 0; e < edges; ++e)
          if (edge[3 * e] == a && edge[3 * e + 1] == b) break;
        if (e == edges) {
          double p[3], n;
          int d;
          for (d = 0; d < 3; ++d) p[d] = V[3 * a + d] + V[3 * b + d];
          n = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
          for (d = 0; d < 3; ++d) V[3 * nv + d] = p[d] / n;
          edge[3 * e] = a, edge[3 * e + 1] = b, edge[3 * e + 2] = (uint32_t)nv++;
          ++edges;
        }
        m[k] = edge[3 * e + 2];
      }
      {
        const uint32_t split[12] = {c[0], m[0], m[2], c[1], m[1], m[0],
                                    c[2], m[2], m[1], m[0], m[1], m[2]};
        memcpy(G + 12 * f, split, sizeof split);
      }
    }
    memcpy(F, G, nf * 12 * sizeof *F);
    nf *= 4;
    free(G);
    free(edge);
  }
  *V_out = V;
  *F_out = F;
  *face_count = nf;
  return nv;
}

/* Mean and max distance of the vertices from the unit sphere. */
static void sphere_distance(const double* V, size_t nv, double* mean, double* max) {
  size_t i;
  *mean = 0, *max = 0;
  for (i = 0; i < nv; ++i) {
    const double d =
        fabs(sqrt(V[3 * i] * V[3 * i] + V[3 * i + 1] * V[3 * i + 1] + V[3 * i + 2] * V[3 * i + 2]) -
             1.0);
    *mean += d;
    if (d > *max) *max = d;
  }
  *mean /= (double)nv;
}

static int print_progress(const char* phase, double fraction, void* user_data) {
  (void)user_data;
  if (fraction == 1.0) printf("    progress: %s done\n", phase);
  return 0; /* non-zero would cancel */
}

int main(void) {
  double *clean, *noisy, *X;
  uint32_t* F;
  size_t nf, nv, i;
  unsigned long long rng = 12345;
  double mean, max;
  fm_mesh* mesh;
  fm_problem* problem;
  fm_targets targets;
  fm_solve_report report;
  fm_precompute_report pre;

  printf("fairmesh %s (C ABI %d), stages: %s\n", fm_version(NULL, NULL, NULL), fm_abi_version(),
         fm_capabilities());

  nv = icosphere(4, &clean, &F, &nf);
  noisy = malloc(nv * 3 * sizeof *noisy);
  X = malloc(nv * 3 * sizeof *X);
  for (i = 0; i < nv; ++i) {
    double s;
    rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
    s = 1.0 + 0.02 * ((double)(rng >> 11) / 9007199254740992.0 * 2.0 - 1.0);
    noisy[3 * i] = clean[3 * i] * s;
    noisy[3 * i + 1] = clean[3 * i + 1] * s;
    noisy[3 * i + 2] = clean[3 * i + 2] * s;
  }
  CALL(fm_mesh_create(noisy, nv, NULL, nf, F, 3 * nf, &mesh));
  sphere_distance(noisy, nv, &mean, &max);
  printf("noisy sphere: %zu vertices, %zu triangles; distance to the sphere mean %.5f max %.5f\n",
         nv, nf, mean, max);

  /* 1. global fairing: L X = 0 with face barycenter rows (lambda = 0.3) */
  CALL(fm_problem_create(nv, &problem));
  CALL(fm_problem_set_laplacian(problem, mesh, NULL));
  CALL(fm_problem_add_mesh_face_constraints(problem, mesh, 0.3));
  fm_targets_default(&targets);
  targets.reference = noisy;
  targets.vertex_count = nv;
  fm_solve_report_default(&report);
  CALL(fm_problem_solve(problem, &targets, X, nv, print_progress, NULL, &report));
  sphere_distance(X, nv, &mean, &max);
  printf("faired (lambda 0.3): distance mean %.5f max %.5f, residual %.1e\n", mean, max,
         report.residual);

  /* 2. a drag session: pin three handles, move them, re-solve (no refactoring) */
  {
    const uint32_t handles[3] = {0, 3, 7};
    double pin_targets[9];
    int step, factorizations;
    CALL(fm_problem_add_pins(problem, handles, 3));
    fm_precompute_report_default(&pre);
    CALL(fm_problem_precompute(problem, NULL, NULL, &pre));
    printf("session: %d unknowns, factor nnz %zu, factorization %.3f s\n", pre.unknowns,
           pre.nnz_factor, pre.factorization_seconds);
    factorizations = pre.factorizations;
    for (step = 1; step <= 4; ++step) {
      int h;
      for (h = 0; h < 3; ++h)
        for (i = 0; i < 3; ++i)
          pin_targets[3 * h + i] = noisy[3 * handles[h] + i] * (1.0 + 0.1 * step);
      targets.pin_targets = pin_targets;
      CALL(fm_problem_solve(problem, &targets, X, nv, NULL, NULL, &report));
      printf("  drag %d: handle 0 at (%.3f, %.3f, %.3f), solve %.4f s\n", step, X[3 * handles[0]],
             X[3 * handles[0] + 1], X[3 * handles[0] + 2], report.solve_seconds);
    }
    CALL(fm_problem_get_precompute_report(problem, &pre));
    printf("session: %d refactorization(s) during the 4 drags\n",
           pre.factorizations - factorizations);
  }
  fm_problem_destroy(problem);

  /* 3. the registered stages: list them with their options; run denoise
   * through the generic runner when this build has it */
  {
    size_t i, k, n = fm_stage_count();
    printf("stages in this build: %zu (%s)\n", n, fm_capabilities());
    for (i = 0; i < n; ++i) {
      const char* name = NULL;
      fm_stage_info info;
      fm_stage_info_default(&info);
      CALL(fm_stage_name(i, &name));
      CALL(fm_stage_get_info(name, &info));
      printf("  %s: %s\n", name, info.summary);
      for (k = 0; k < info.option_count; ++k) {
        fm_option_spec spec;
        fm_option_spec_default(&spec);
        CALL(fm_stage_option(name, k, &spec));
        printf("    %s = %s  %s\n", spec.name, spec.default_value, spec.help);
      }
    }
    if (strstr(fm_capabilities(), ",denoise") != NULL) {
      CALL(fm_run_stage(mesh, "denoise", NULL, print_progress, NULL));
      CALL(fm_mesh_get_positions(mesh, X, nv));
      sphere_distance(X, nv, &mean, &max);
      printf("denoise (defaults): distance mean %.5f max %.5f\n", mean, max);
    }
    if (strstr(fm_capabilities(), ",simplify") != NULL &&
        strstr(fm_capabilities(), ",improve") != NULL) {
      fm_simplify_options so;
      fm_improve_options io;
      fm_mesh_info mi;
      double* Y;
      fm_simplify_options_default(&so); /* the registered defaults, size = sizeof so */
      fm_improve_options_default(&io);
      so.ratio = 0.25;
      io.projection = FM_IMPROVE_PROJECTION_PROJECT_AND_RESOLVE;
      CALL(fm_simplify_improve(mesh, &so, &io, NULL, NULL));
      fm_mesh_info_default(&mi);
      CALL(fm_mesh_get_info(mesh, &mi));
      Y = (double*)malloc(mi.vertex_count * 3 * sizeof(double));
      CALL(fm_mesh_get_positions(mesh, Y, mi.vertex_count));
      sphere_distance(Y, mi.vertex_count, &mean, &max);
      printf(
          "simplify+improve (ratio 0.25): %zu faces, %zu vertices, distance mean %.5f max "
          "%.5f\n",
          mi.face_count, mi.vertex_count, mean, max);
      free(Y);
    }
  }

  fm_mesh_destroy(mesh);
  free(clean);
  free(noisy);
  free(X);
  free(F);
  return 0;
}
