/* Tests of the fairmesh C API, written in C99 against fairmesh.h only.
 *
 *   test_c_api            runs every test
 *   test_c_api NAME...    runs the named tests (CTest registers one per name)
 *
 * Exit status 0 when every check passed. Fixtures are generated in code. */
#include <math.h>
#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fairmesh/fairmesh.h"

#if defined(__unix__) || defined(__APPLE__)
#include <pthread.h>
#define HAVE_PTHREAD 1
#endif

/* ------------------------------------------------------------ tiny harness */

static int g_failures = 0;
static int g_checks = 0;

#define CHECK(cond)                                                            \
  do {                                                                         \
    ++g_checks;                                                                \
    if (!(cond)) {                                                             \
      ++g_failures;                                                            \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
    }                                                                          \
  } while (0)

#define CHECK_NEAR(a, b, tol)                                                                  \
  do {                                                                                         \
    double a_ = (a), b_ = (b);                                                                 \
    ++g_checks;                                                                                \
    if (!(fabs(a_ - b_) <= (tol))) {                                                           \
      ++g_failures;                                                                            \
      fprintf(stderr, "%s:%d: CHECK_NEAR failed: %s = %.17g, %s = %.17g (tol %g)\n", __FILE__, \
              __LINE__, #a, a_, #b, b_, (double)(tol));                                        \
    }                                                                                          \
  } while (0)

/* The call returns `code` and leaves a non-empty message containing `text`. */
#define CHECK_ERROR(call, code, text)                                                        \
  do {                                                                                       \
    fm_status s_ = (call);                                                                   \
    const char* m_ = fm_last_error_message();                                                \
    ++g_checks;                                                                              \
    if (s_ != (code) || m_ == NULL || m_[0] == '\0' || strstr(m_, (text)) == NULL) {         \
      ++g_failures;                                                                          \
      fprintf(stderr, "%s:%d: %s returned %s (\"%s\"), expected %s with \"%s\"\n", __FILE__, \
              __LINE__, #call, fm_status_string(s_), m_ ? m_ : "(null)", #code, (text));     \
    }                                                                                        \
  } while (0)

#define CHECK_OK(call)                                                                         \
  do {                                                                                         \
    fm_status s_ = (call);                                                                     \
    ++g_checks;                                                                                \
    if (s_ != FM_OK) {                                                                         \
      ++g_failures;                                                                            \
      fprintf(stderr, "%s:%d: %s returned %s: %s\n", __FILE__, __LINE__, #call,                \
              fm_status_string(s_), fm_last_error_message());                                  \
    } else if (fm_last_error_message()[0] != '\0') {                                           \
      ++g_failures;                                                                            \
      fprintf(stderr, "%s:%d: %s succeeded but left the message \"%s\"\n", __FILE__, __LINE__, \
              #call, fm_last_error_message());                                                 \
    }                                                                                          \
  } while (0)

/* ------------------------------------------------------------ fixtures */

typedef struct {
  double* V; /* #V*3 */
  size_t nv;
  uint32_t* F; /* #F*3 */
  size_t nf;
} trimesh;

static void trimesh_free(trimesh* m) {
  free(m->V);
  free(m->F);
  m->V = NULL;
  m->F = NULL;
}

/* Unit icosphere with `level` 1-to-4 splits: 10*4^level + 2 vertices. */
static trimesh icosphere(int level) {
  static const double ico_v[12][3] = {
      {-1, 1.618033988749895, 0},  {1, 1.618033988749895, 0},   {-1, -1.618033988749895, 0},
      {1, -1.618033988749895, 0},  {0, -1, 1.618033988749895},  {0, 1, 1.618033988749895},
      {0, -1, -1.618033988749895}, {0, 1, -1.618033988749895},  {1.618033988749895, 0, -1},
      {1.618033988749895, 0, 1},   {-1.618033988749895, 0, -1}, {-1.618033988749895, 0, 1}};
  static const uint32_t ico_f[20][3] = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  trimesh m;
  size_t max_v = 12, max_f = 20;
  size_t i;
  int l;
  for (l = 0; l < level; ++l) {
    max_v += max_f * 3 / 2;
    max_f *= 4;
  }
  m.V = (double*)malloc(max_v * 3 * sizeof(double));
  m.F = (uint32_t*)malloc(max_f * 3 * sizeof(uint32_t));
  m.nv = 12;
  m.nf = 20;
  for (i = 0; i < 12; ++i) {
    double n =
        sqrt(ico_v[i][0] * ico_v[i][0] + ico_v[i][1] * ico_v[i][1] + ico_v[i][2] * ico_v[i][2]);
    m.V[3 * i] = ico_v[i][0] / n;
    m.V[3 * i + 1] = ico_v[i][1] / n;
    m.V[3 * i + 2] = ico_v[i][2] / n;
  }
  memcpy(m.F, ico_f, sizeof ico_f);
  for (l = 0; l < level; ++l) {
    /* edge midpoints through a (min, max) -> vertex table kept per vertex */
    size_t nf = m.nf, f;
    uint32_t* mid_key = (uint32_t*)malloc(nf * 3 * sizeof(uint32_t) * 2);
    uint32_t* mid_val = (uint32_t*)malloc(nf * 3 * sizeof(uint32_t));
    size_t mids = 0;
    uint32_t* G = (uint32_t*)malloc(nf * 12 * sizeof(uint32_t));
    for (f = 0; f < nf; ++f) {
      uint32_t c[3], mv[3];
      int k;
      for (k = 0; k < 3; ++k) c[k] = m.F[3 * f + k];
      for (k = 0; k < 3; ++k) {
        uint32_t a = c[k], b = c[(k + 1) % 3], lo = a < b ? a : b, hi = a < b ? b : a;
        size_t j, found = (size_t)-1;
        for (j = 0; j < mids; ++j)
          if (mid_key[2 * j] == lo && mid_key[2 * j + 1] == hi) {
            found = j;
            break;
          }
        if (found == (size_t)-1) {
          double p[3], n;
          int d;
          for (d = 0; d < 3; ++d) p[d] = m.V[3 * a + d] + m.V[3 * b + d];
          n = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
          for (d = 0; d < 3; ++d) m.V[3 * m.nv + d] = p[d] / n;
          mid_key[2 * mids] = lo;
          mid_key[2 * mids + 1] = hi;
          mid_val[mids] = (uint32_t)m.nv;
          found = mids++;
          ++m.nv;
        }
        mv[k] = mid_val[found];
      }
      /* mv[0] = mid(c0,c1), mv[1] = mid(c1,c2), mv[2] = mid(c2,c0) */
      G[12 * f + 0] = c[0], G[12 * f + 1] = mv[0], G[12 * f + 2] = mv[2];
      G[12 * f + 3] = c[1], G[12 * f + 4] = mv[1], G[12 * f + 5] = mv[0];
      G[12 * f + 6] = c[2], G[12 * f + 7] = mv[2], G[12 * f + 8] = mv[1];
      G[12 * f + 9] = mv[0], G[12 * f + 10] = mv[1], G[12 * f + 11] = mv[2];
    }
    memcpy(m.F, G, nf * 12 * sizeof(uint32_t));
    m.nf = nf * 4;
    free(G);
    free(mid_key);
    free(mid_val);
  }
  return m;
}

static unsigned long long g_rng = 88172645463325252ULL;
static double uniform01(void) {
  g_rng ^= g_rng << 13;
  g_rng ^= g_rng >> 7;
  g_rng ^= g_rng << 17;
  return (double)(g_rng >> 11) * (1.0 / 9007199254740992.0);
}

/* Copy of V with every vertex moved radially by uniform noise in [-a, a]. */
static double* radial_noise(const double* V, size_t nv, double a) {
  double* N = (double*)malloc(nv * 3 * sizeof(double));
  size_t i;
  for (i = 0; i < nv; ++i) {
    double s = 1.0 + a * (2.0 * uniform01() - 1.0);
    N[3 * i] = V[3 * i] * s;
    N[3 * i + 1] = V[3 * i + 1] * s;
    N[3 * i + 2] = V[3 * i + 2] * s;
  }
  return N;
}

/* Mean | |x| - 1 | over vertices: distance to the unit sphere. */
static double sphere_error(const double* V, size_t nv) {
  double sum = 0;
  size_t i;
  for (i = 0; i < nv; ++i)
    sum +=
        fabs(sqrt(V[3 * i] * V[3 * i] + V[3 * i + 1] * V[3 * i + 1] + V[3 * i + 2] * V[3 * i + 2]) -
             1.0);
  return sum / (double)nv;
}

static double max_abs_diff(const double* a, const double* b, size_t n) {
  double m = 0;
  size_t i;
  for (i = 0; i < n; ++i) {
    double d = fabs(a[i] - b[i]);
    if (d > m || d != d) m = d != d ? INFINITY : d;
  }
  return m;
}

static fm_mesh* make_mesh(const trimesh* t, const double* V) {
  fm_mesh* mesh = NULL;
  fm_status s = fm_mesh_create(V ? V : t->V, t->nv, NULL, t->nf, t->F, 3 * t->nf, &mesh);
  if (s != FM_OK) {
    fprintf(stderr, "fm_mesh_create failed: %s\n", fm_last_error_message());
    exit(2);
  }
  return mesh;
}

/* A fairing problem: Laplacian of `mesh`, face barycenter rows of weight lambda. */
static fm_problem* fairing_problem(const fm_mesh* mesh, size_t nv, double lambda) {
  fm_problem* p = NULL;
  CHECK_OK(fm_problem_create(nv, &p));
  CHECK_OK(fm_problem_set_laplacian(p, mesh, NULL));
  CHECK_OK(fm_problem_add_mesh_face_constraints(p, mesh, lambda));
  return p;
}

/* ------------------------------------------------------------ tests */

static void test_version(void) {
  int major = -1, minor = -1, patch = -1;
  const char* v = fm_version(&major, &minor, &patch);
  char expected[64];
  CHECK(v != NULL);
  CHECK(major >= 0 && minor >= 0 && patch >= 0);
  snprintf(expected, sizeof expected, "%d.%d.%d", major, minor, patch);
  CHECK(strcmp(v, expected) == 0);
  CHECK(fm_version(NULL, NULL, NULL) == v);
  CHECK(fm_abi_version() == FM_ABI_VERSION);
  CHECK(strstr(fm_capabilities(), "optimizer") != NULL);
  CHECK(strcmp(fm_status_string(FM_ERROR_CANCELLED), "FM_ERROR_CANCELLED") == 0);
  CHECK(strcmp(fm_status_string((fm_status)99), "FM_ERROR_UNKNOWN") == 0);
}

static void test_mesh_roundtrip(void) {
  trimesh t = icosphere(2);
  fm_mesh* mesh = make_mesh(&t, NULL);
  fm_mesh_info info;
  double* V = (double*)malloc(t.nv * 3 * sizeof(double));
  float* Vf = (float*)malloc(t.nv * 3 * sizeof(float));
  uint32_t* F = (uint32_t*)malloc(t.nf * 3 * sizeof(uint32_t));
  uint32_t* sizes = (uint32_t*)malloc(t.nf * sizeof(uint32_t));
  double* uv = (double*)malloc(t.nf * 3 * 2 * sizeof(double));
  double* uv_back = (double*)malloc(t.nf * 3 * 2 * sizeof(double));
  int32_t* origin = (int32_t*)malloc(t.nf * 3 * sizeof(int32_t));
  size_t i, layer = 99, shape = 99;
  int ok;

  CHECK(t.nv == 162 && t.nf == 320);
  fm_mesh_info_default(&info);
  CHECK(info.size == sizeof info);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  CHECK(info.vertex_count == 162);
  CHECK(info.face_count == 320);
  CHECK(info.index_count == 960);
  CHECK(info.triangulated == 1);
  CHECK(info.uv_layer_count == 0 && info.shape_count == 0 && info.connectivity_changes == 0);

  CHECK_OK(fm_mesh_get_positions(mesh, V, t.nv));
  CHECK(max_abs_diff(V, t.V, t.nv * 3) == 0.0);
  CHECK_OK(fm_mesh_get_positions_f(mesh, Vf, t.nv));
  ok = 1;
  for (i = 0; i < t.nv * 3; ++i) ok &= Vf[i] == (float)t.V[i];
  CHECK(ok);
  CHECK_OK(fm_mesh_get_faces(mesh, sizes, t.nf, F, 3 * t.nf));
  CHECK(memcmp(F, t.F, t.nf * 3 * sizeof(uint32_t)) == 0);
  ok = 1;
  for (i = 0; i < t.nf; ++i) ok &= sizes[i] == 3;
  CHECK(ok);
  CHECK_OK(fm_mesh_get_faces(mesh, NULL, 0, F, 3 * t.nf));

  /* per-corner UVs: spherical coordinates of the corner's vertex */
  for (i = 0; i < t.nf * 3; ++i) {
    const double* p = t.V + 3 * t.F[i];
    uv[2 * i] = atan2(p[1], p[0]);
    uv[2 * i + 1] = p[2];
  }
  CHECK_OK(fm_mesh_add_uvs(mesh, uv, t.nf * 3, FM_DOMAIN_CORNER, &layer));
  CHECK(layer == 0);
  CHECK_OK(fm_mesh_get_uvs(mesh, 0, uv_back, t.nf * 3));
  CHECK(max_abs_diff(uv, uv_back, t.nf * 6) == 0.0);
  {
    fm_domain d = FM_DOMAIN_VERTEX;
    CHECK_OK(fm_mesh_get_uv_domain(mesh, 0, &d));
    CHECK(d == FM_DOMAIN_CORNER);
  }

  /* a shape: the sphere scaled by 2 */
  for (i = 0; i < t.nv * 3; ++i) V[i] = 2.0 * t.V[i];
  CHECK_OK(fm_mesh_add_shape(mesh, V, t.nv, &shape));
  CHECK(shape == 0);
  memset(V, 0, t.nv * 3 * sizeof(double));
  CHECK_OK(fm_mesh_get_shape(mesh, 0, V, t.nv));
  CHECK(V[0] == 2.0 * t.V[0] && V[3 * t.nv - 1] == 2.0 * t.V[3 * t.nv - 1]);

  /* origins are the identity before any connectivity change */
  CHECK_OK(fm_mesh_get_vertex_origin(mesh, origin, t.nv));
  CHECK(origin[0] == 0 && origin[t.nv - 1] == (int32_t)t.nv - 1);
  CHECK_OK(fm_mesh_get_corner_origin(mesh, origin, 3 * t.nf));
  CHECK(origin[3 * t.nf - 1] == (int32_t)(3 * t.nf - 1));
  {
    /* transfer_vertex_data is the identity too */
    double* w = (double*)malloc(t.nv * 2 * sizeof(double));
    double* w2 = (double*)malloc(t.nv * 2 * sizeof(double));
    for (i = 0; i < t.nv * 2; ++i) w[i] = (double)i * 0.5;
    CHECK_OK(fm_mesh_transfer_vertex_data(mesh, w, t.nv, 2, w2, t.nv));
    CHECK(max_abs_diff(w, w2, t.nv * 2) == 0.0);
    free(w);
    free(w2);
  }

  /* clone is independent */
  {
    fm_mesh* copy = NULL;
    CHECK_OK(fm_mesh_clone(mesh, &copy));
    for (i = 0; i < t.nv * 3; ++i) V[i] = 0.0;
    CHECK_OK(fm_mesh_set_positions(copy, V, t.nv));
    CHECK_OK(fm_mesh_get_positions(mesh, V, t.nv));
    CHECK(max_abs_diff(V, t.V, t.nv * 3) == 0.0);
    fm_mesh_destroy(copy);
  }

  /* vertex normals of a sphere are radial */
  {
    double* N = (double*)malloc(t.nv * 3 * sizeof(double));
    double worst = 1.0;
    CHECK_OK(fm_mesh_compute_normals(mesh, FM_DOMAIN_VERTEX, N, t.nv));
    for (i = 0; i < t.nv; ++i) {
      double d =
          N[3 * i] * t.V[3 * i] + N[3 * i + 1] * t.V[3 * i + 1] + N[3 * i + 2] * t.V[3 * i + 2];
      if (d < worst) worst = d;
    }
    CHECK(worst > 0.99);
    free(N);
  }
  fm_mesh_destroy(mesh);
  fm_mesh_destroy(NULL);
  free(V);
  free(Vf);
  free(F);
  free(sizes);
  free(uv);
  free(uv_back);
  free(origin);
  trimesh_free(&t);
}

/* A cube of 6 quads; per-corner normals make its edges hard. */
static void test_polygons_and_corner_normals(void) {
  static const double V[8 * 3] = {-1, -1, -1, 1, -1, -1, 1, 1, -1, -1, 1, -1,
                                  -1, -1, 1,  1, -1, 1,  1, 1, 1,  -1, 1, 1};
  static const uint32_t sizes[6] = {4, 4, 4, 4, 4, 4};
  static const uint32_t quads[24] = {0, 3, 2, 1, 4, 5, 6, 7, 0, 1, 5, 4,
                                     2, 3, 7, 6, 1, 2, 6, 5, 0, 4, 7, 3};
  static const double face_n[6][3] = {{0, 0, -1}, {0, 0, 1}, {0, -1, 0},
                                      {0, 1, 0},  {1, 0, 0}, {-1, 0, 0}};
  fm_mesh* mesh = NULL;
  double n_in[24 * 3], n_out[24 * 3], nv[8 * 3];
  fm_mesh_info info;
  size_t f, k;
  CHECK_OK(fm_mesh_create(V, 8, sizes, 6, quads, 24, &mesh));
  fm_mesh_info_default(&info);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  CHECK(info.face_count == 6 && info.index_count == 24 && info.triangulated == 0);
  for (f = 0; f < 6; ++f)
    for (k = 0; k < 4; ++k) memcpy(n_in + 3 * (4 * f + k), face_n[f], sizeof face_n[f]);
  CHECK_OK(fm_mesh_set_normals(mesh, n_in, 24, FM_DOMAIN_CORNER));
  CHECK_OK(fm_mesh_compute_normals(mesh, FM_DOMAIN_CORNER, n_out, 24));
  CHECK(max_abs_diff(n_in, n_out, 72) < 1e-15);
  /* without grouping normals, corners share the vertex normal (diagonal) */
  CHECK_OK(fm_mesh_compute_normals(mesh, FM_DOMAIN_VERTEX, nv, 8));
  CHECK_NEAR(nv[0], -1.0 / sqrt(3.0), 1e-15);
  CHECK_NEAR(nv[20], 1.0 / sqrt(3.0), 1e-15);
  CHECK_OK(fm_mesh_set_normals(mesh, NULL, 0, FM_DOMAIN_CORNER));
  CHECK_OK(fm_mesh_compute_normals(mesh, FM_DOMAIN_CORNER, n_out, 24));
  CHECK_NEAR(n_out[0], -1.0 / sqrt(3.0), 1e-15);

  /* a fairing problem on the quad mesh: uniform Laplacian over the quad edges,
   * two opposite corners pinned; the rest settles between them */
  {
    fm_problem* p = NULL;
    uint32_t pins[2] = {0, 6};
    fm_targets t;
    double X[24];
    CHECK_OK(fm_problem_create(8, &p));
    CHECK_OK(fm_problem_set_laplacian(p, mesh, NULL));
    CHECK_OK(fm_problem_add_pins(p, pins, 2));
    fm_targets_default(&t);
    t.reference = V;
    t.vertex_count = 8;
    CHECK_OK(fm_problem_solve(p, &t, X, 8, NULL, NULL, NULL));
    CHECK(memcmp(X, V, 3 * sizeof(double)) == 0);
    CHECK(memcmp(X + 18, V + 18, 3 * sizeof(double)) == 0);
    /* harmonic on the cube graph: by symmetry vertex 1 (neighbour of 0) is at
     * x = 1/5... solve L x = 0 with x0 = -1, x6 = 1 per coordinate: vertices at
     * graph distance 1 from 0 get -1/5 + ... ; check only the symmetry sum */
    CHECK_NEAR(X[3 * 1 + 0] + X[3 * 7 + 0], 0.0, 1e-12);
    CHECK_NEAR(X[3 * 3 + 1] + X[3 * 5 + 1], 0.0, 1e-12);
    fm_problem_destroy(p);
  }
  fm_mesh_destroy(mesh);
}

static void test_mesh_errors(void) {
  static const double V[4 * 3] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
  static const uint32_t F[4 * 3] = {0, 2, 1, 0, 1, 3, 1, 2, 3, 0, 3, 2};
  double bad[4 * 3];
  uint32_t badF[4 * 3];
  uint32_t sizes[2] = {3, 2};
  fm_mesh* mesh = NULL;
  fm_mesh* out = (fm_mesh*)0x1;
  double buf[12];
  uint8_t locks[4] = {0, 1, 0, 0};
  fm_mesh_info info;

  CHECK_ERROR(fm_mesh_create(V, 4, NULL, 4, F, 12, NULL), FM_ERROR_INVALID_ARGUMENT, "out is NULL");
  CHECK_ERROR(fm_mesh_create(NULL, 4, NULL, 4, F, 12, &out), FM_ERROR_INVALID_ARGUMENT,
              "position is NULL");
  CHECK(out == NULL); /* cleared on failure */
  CHECK_ERROR(fm_mesh_create(V, 4, NULL, 4, NULL, 12, &out), FM_ERROR_INVALID_ARGUMENT,
              "indices is NULL");
  CHECK_ERROR(fm_mesh_create(V, 4, NULL, 4, F, 11, &out), FM_ERROR_INVALID_ARGUMENT,
              "11 indices for 4 triangles");
  memcpy(badF, F, sizeof F);
  badF[7] = 4;
  CHECK_ERROR(fm_mesh_create(V, 4, NULL, 4, badF, 12, &out), FM_ERROR_INVALID_ARGUMENT,
              "face 2 references vertex 4");
  badF[7] = 1;
  CHECK_ERROR(fm_mesh_create(V, 4, NULL, 4, badF, 12, &out), FM_ERROR_INVALID_ARGUMENT,
              "face 2 uses vertex 1 twice");
  CHECK_ERROR(fm_mesh_create(V, 4, sizes, 2, F, 5, &out), FM_ERROR_INVALID_ARGUMENT,
              "face 1 has 2 corners");
  sizes[1] = 4;
  CHECK_ERROR(fm_mesh_create(V, 4, sizes, 2, F, 6, &out), FM_ERROR_INVALID_ARGUMENT,
              "add up to 7 corners but 6");
  memcpy(bad, V, sizeof V);
  bad[4] = NAN;
  CHECK_ERROR(fm_mesh_create(bad, 4, NULL, 4, F, 12, &out), FM_ERROR_INPUT,
              "position of vertex 1 is not finite");
  bad[4] = INFINITY;
  CHECK_ERROR(fm_mesh_create(bad, 4, NULL, 4, F, 12, &out), FM_ERROR_INPUT, "not finite");

  CHECK_OK(fm_mesh_create(V, 4, NULL, 4, F, 12, &mesh));
  CHECK_ERROR(fm_mesh_get_positions(NULL, buf, 4), FM_ERROR_INVALID_ARGUMENT, "mesh is NULL");
  CHECK_ERROR(fm_mesh_get_positions(mesh, NULL, 4), FM_ERROR_INVALID_ARGUMENT, "out is NULL");
  CHECK_ERROR(fm_mesh_get_positions(mesh, buf, 3), FM_ERROR_INVALID_ARGUMENT,
              "room for 3, 4 needed");
  CHECK_ERROR(fm_mesh_get_faces(mesh, NULL, 0, badF, 11), FM_ERROR_INVALID_ARGUMENT,
              "indices has room for 11, 12 needed");
  CHECK_ERROR(fm_mesh_get_faces(mesh, NULL, 0, NULL, 0), FM_ERROR_INVALID_ARGUMENT, "both NULL");
  CHECK_ERROR(fm_mesh_set_positions(mesh, V, 3), FM_ERROR_INVALID_ARGUMENT, "3 positions for 4");
  CHECK_ERROR(fm_mesh_set_positions(mesh, bad, 4), FM_ERROR_INPUT, "not finite");
  CHECK_ERROR(fm_mesh_add_uvs(mesh, V, 5, FM_DOMAIN_VERTEX, NULL), FM_ERROR_INVALID_ARGUMENT,
              "5 UVs for 4 vertices");
  CHECK_ERROR(fm_mesh_add_uvs(mesh, V, 4, FM_DOMAIN_CORNER, NULL), FM_ERROR_INVALID_ARGUMENT,
              "4 UVs for 12 corners");
  CHECK_ERROR(fm_mesh_add_uvs(mesh, V, 4, (fm_domain)7, NULL), FM_ERROR_INVALID_ARGUMENT,
              "unknown domain");
  CHECK_ERROR(fm_mesh_get_uvs(mesh, 0, buf, 4), FM_ERROR_INVALID_ARGUMENT,
              "UV layer 0 does not exist");
  CHECK_ERROR(fm_mesh_add_shape(mesh, V, 2, NULL), FM_ERROR_INVALID_ARGUMENT,
              "2 shape positions for 4");
  CHECK_ERROR(fm_mesh_add_shape(mesh, bad, 4, NULL), FM_ERROR_INPUT, "not finite");
  CHECK_ERROR(fm_mesh_get_shape(mesh, 0, buf, 4), FM_ERROR_INVALID_ARGUMENT,
              "shape 0 does not exist");
  CHECK_ERROR(fm_mesh_set_vertex_locks(mesh, locks, 3), FM_ERROR_INVALID_ARGUMENT,
              "3 locks for 4 vertices");
  CHECK_OK(fm_mesh_set_vertex_locks(mesh, locks, 4));
  CHECK_ERROR(fm_mesh_set_normals(mesh, V, 3, FM_DOMAIN_VERTEX), FM_ERROR_INVALID_ARGUMENT,
              "3 normals for 4");
  CHECK_ERROR(fm_mesh_compute_normals(mesh, FM_DOMAIN_CORNER, buf, 4), FM_ERROR_INVALID_ARGUMENT,
              "room for 4, 12 needed");
  CHECK_ERROR(fm_mesh_get_vertex_origin(NULL, NULL, 0), FM_ERROR_INVALID_ARGUMENT, "mesh is NULL");
  CHECK_ERROR(fm_mesh_transfer_vertex_data(mesh, V, 3, 1, buf, 4), FM_ERROR_INVALID_ARGUMENT,
              "3 source vertices");
  CHECK_ERROR(fm_mesh_transfer_vertex_data(mesh, V, 4, 0, buf, 4), FM_ERROR_INVALID_ARGUMENT,
              "components is 0");

  /* versioned structs: too small is refused, larger with zero tail accepted,
   * larger with unknown non-zero fields refused */
  CHECK_ERROR(fm_mesh_info_init(&info, 4), FM_ERROR_INVALID_ARGUMENT, "struct_size 4");
  CHECK_ERROR(fm_mesh_info_init(NULL, sizeof info), FM_ERROR_INVALID_ARGUMENT, "is NULL");
  fm_mesh_info_default(&info);
  info.size = 8;
  CHECK_ERROR(fm_mesh_get_info(mesh, &info), FM_ERROR_INVALID_ARGUMENT, "info has size 8");
  {
    struct {
      fm_mesh_info info;
      uint64_t newer_field;
    } big;
    CHECK_OK(fm_mesh_info_init(&big.info, sizeof big));
    CHECK(big.info.size == sizeof big && big.newer_field == 0);
    CHECK_OK(fm_mesh_get_info(mesh, &big.info));
    CHECK(big.info.vertex_count == 4 && big.info.has_vertex_locks == 1 &&
          big.info.size == sizeof big);
    big.newer_field = 1;
    CHECK_ERROR(fm_mesh_get_info(mesh, &big.info), FM_ERROR_INVALID_ARGUMENT, "does not know");
  }
  /* a successful call clears the message */
  CHECK_ERROR(fm_mesh_get_positions(mesh, buf, 0), FM_ERROR_INVALID_ARGUMENT, "room for 0");
  CHECK_OK(fm_mesh_get_positions(mesh, buf, 4));
  CHECK(fm_last_error_message()[0] == '\0');
  fm_mesh_destroy(mesh);
}

/* The optimizer as a fairing filter: a noisy sphere gets closer to the sphere. */
static void test_fairing_reduces_noise(void) {
  trimesh t = icosphere(3);
  double* noisy = radial_noise(t.V, t.nv, 0.03);
  double* X = (double*)malloc(t.nv * 3 * sizeof(double));
  fm_mesh* mesh = make_mesh(&t, noisy);
  fm_problem* p = fairing_problem(mesh, t.nv, 0.3);
  fm_targets targets;
  fm_solve_report report;
  fm_precompute_report pre;
  double e0, e1;
  fm_targets_default(&targets);
  targets.reference = noisy;
  targets.vertex_count = t.nv;
  fm_solve_report_default(&report);
  CHECK_OK(fm_problem_solve(p, &targets, X, t.nv, NULL, NULL, &report));
  e0 = sphere_error(noisy, t.nv);
  e1 = sphere_error(X, t.nv);
  printf("fairing: noisy %.5f -> faired %.5f (mean distance to the unit sphere), residual %.2e\n",
         e0, e1, report.residual);
  CHECK(e0 > 0.01);
  CHECK(e1 < 0.5 * e0);
  CHECK(report.residual < 1e-10);
  CHECK(report.energy_after[FM_TERM_LAPLACIAN] < report.energy_before[FM_TERM_LAPLACIAN]);
  /* the face rows' targets are the reference's own sums: zero up to rounding */
  CHECK(report.energy_before[FM_TERM_FACE] < 1e-24);
  CHECK(report.converged == 1 && report.iterations == 0);
  fm_precompute_report_default(&pre);
  CHECK_OK(fm_problem_get_precompute_report(p, &pre));
  CHECK(pre.factorizations == 1 && pre.unknowns == (int32_t)t.nv);
  CHECK(pre.backend == FM_SOLVER_CHOLMOD);
  CHECK(pre.nnz_factor > 0 && pre.rows == t.nv + t.nf);
  fm_problem_destroy(p);
  fm_mesh_destroy(mesh);
  free(noisy);
  free(X);
  trimesh_free(&t);
}

/* Pins are met exactly; only pin targets change between solves, so nothing is
 * refactored, and each result equals a fresh problem's solve. */
static void test_pins_and_multi_solve(void) {
  trimesh t = icosphere(3);
  fm_mesh* mesh = make_mesh(&t, NULL);
  fm_problem* session = NULL;
  uint32_t pins[3] = {0, 5, 100};
  double targets_k[3][9];
  double* X = (double*)malloc(t.nv * 3 * sizeof(double));
  double* Y = (double*)malloc(t.nv * 3 * sizeof(double));
  double* B = (double*)malloc(3 * t.nv * 3 * sizeof(double));
  fm_precompute_report pre;
  fm_solve_report reports[3];
  fm_targets tg[3];
  int k, j;

  CHECK_OK(fm_problem_create(t.nv, &session));
  CHECK_OK(fm_problem_set_laplacian(session, mesh, NULL));
  CHECK_OK(fm_problem_add_mesh_face_constraints(session, mesh, 0.1));
  CHECK_OK(fm_problem_add_pins(session, pins, 3));
  fm_precompute_report_default(&pre);
  CHECK_OK(fm_problem_precompute(session, NULL, NULL, &pre));
  CHECK(pre.factorizations == 1 && pre.unknowns == (int32_t)t.nv - 3);
  /* a second precompute with nothing changed does nothing */
  CHECK_OK(fm_problem_precompute(session, NULL, NULL, &pre));
  CHECK(pre.factorizations == 1);

  /* three drags of the three handles */
  for (k = 0; k < 3; ++k)
    for (j = 0; j < 3; ++j) {
      const double* p = t.V + 3 * pins[j];
      targets_k[k][3 * j] = p[0] * (1.0 + 0.2 * (k + 1));
      targets_k[k][3 * j + 1] = p[1] + 0.1 * k;
      targets_k[k][3 * j + 2] = p[2] - 0.05 * j;
    }
  for (k = 0; k < 3; ++k) {
    fm_problem* fresh = NULL;
    fm_targets_default(&tg[k]);
    tg[k].reference = t.V;
    tg[k].vertex_count = t.nv;
    tg[k].pin_targets = targets_k[k];
    CHECK_OK(fm_problem_solve(session, &tg[k], X, t.nv, NULL, NULL, NULL));
    for (j = 0; j < 3; ++j) {
      /* exactly the target, bit for bit */
      CHECK(memcmp(X + 3 * pins[j], targets_k[k] + 3 * j, 3 * sizeof(double)) == 0);
    }
    /* the handles moved their neighbourhood */
    CHECK(max_abs_diff(X, t.V, t.nv * 3) > 0.05);
    /* fresh problem, same data */
    CHECK_OK(fm_problem_create(t.nv, &fresh));
    CHECK_OK(fm_problem_set_laplacian(fresh, mesh, NULL));
    CHECK_OK(fm_problem_add_mesh_face_constraints(fresh, mesh, 0.1));
    CHECK_OK(fm_problem_add_pins(fresh, pins, 3));
    CHECK_OK(fm_problem_solve(fresh, &tg[k], Y, t.nv, NULL, NULL, NULL));
    CHECK(max_abs_diff(X, Y, t.nv * 3) <= 1e-13);
    fm_problem_destroy(fresh);
  }
  CHECK_OK(fm_problem_get_precompute_report(session, &pre));
  CHECK(pre.factorizations == 1 && pre.refactorizations == 0);

  /* the batch gives the same three solutions */
  for (k = 0; k < 3; ++k) fm_solve_report_default(&reports[k]);
  CHECK_OK(fm_problem_solve_batch(session, tg, 3, B, t.nv, NULL, NULL, reports));
  CHECK_OK(fm_problem_solve(session, &tg[2], X, t.nv, NULL, NULL, NULL));
  CHECK(max_abs_diff(B + 2 * t.nv * 3, X, t.nv * 3) <= 1e-13);
  CHECK(memcmp(B + 1 * t.nv * 3 + 3 * pins[1], targets_k[1] + 3, 3 * sizeof(double)) == 0);
  CHECK(reports[0].residual < 1e-10 && reports[2].residual < 1e-10);
  CHECK_OK(fm_problem_get_precompute_report(session, &pre));
  CHECK(pre.factorizations == 1);

  /* new weights: numeric refactorization only, same as a fresh problem */
  {
    double* w = (double*)malloc(t.nf * sizeof(double));
    fm_problem* fresh = NULL;
    size_t f;
    for (f = 0; f < t.nf; ++f) w[f] = 0.5;
    CHECK_OK(fm_problem_set_weights(session, FM_TERM_FACE, w, t.nf));
    CHECK_OK(fm_problem_solve(session, &tg[0], X, t.nv, NULL, NULL, NULL));
    CHECK_OK(fm_problem_get_precompute_report(session, &pre));
    CHECK(pre.factorizations == 1 && pre.refactorizations == 1);
    CHECK_OK(fm_problem_create(t.nv, &fresh));
    CHECK_OK(fm_problem_set_laplacian(fresh, mesh, NULL));
    CHECK_OK(fm_problem_add_mesh_face_constraints(fresh, mesh, 0.5));
    CHECK_OK(fm_problem_add_pins(fresh, pins, 3));
    CHECK_OK(fm_problem_solve(fresh, &tg[0], Y, t.nv, NULL, NULL, NULL));
    CHECK(max_abs_diff(X, Y, t.nv * 3) <= 1e-12);
    CHECK_ERROR(fm_problem_set_weights(session, FM_TERM_FACE, w, t.nf - 1),
                FM_ERROR_INVALID_ARGUMENT, "1279 weights for 1280 face constraints");
    CHECK_ERROR(fm_problem_set_weights(session, FM_TERM_ANCHOR, w, 1), FM_ERROR_INVALID_ARGUMENT,
                "no settable weights");
    w[3] = -1.0;
    CHECK_ERROR(fm_problem_set_weights(session, FM_TERM_FACE, w, t.nf), FM_ERROR_INVALID_ARGUMENT,
                "weight 3 is negative");
    fm_problem_destroy(fresh);
    free(w);
  }
  /* a structural change refactors from scratch */
  {
    uint32_t v = 7;
    CHECK_OK(fm_problem_add_vertex_constraints(session, &v, 1, NULL, 1.0));
    CHECK_OK(fm_problem_precompute(session, NULL, NULL, &pre));
    CHECK(pre.factorizations == 2);
  }
  fm_problem_destroy(session);
  fm_mesh_destroy(mesh);
  free(X);
  free(Y);
  free(B);
  trimesh_free(&t);
}

/* Every constraint kind with explicit targets: a strong vertex row pulls, an
 * edge/ring/linear row with its own target is honoured. */
static void test_constraint_kinds(void) {
  trimesh t = icosphere(2);
  fm_mesh* mesh = make_mesh(&t, NULL);
  fm_problem* p = NULL;
  uint32_t v0 = 3, edge[2] = {t.F[0], t.F[1]}, ring = 20;
  uint32_t terms[2] = {10, 11};
  double coef[2] = {1.0, -1.0};
  double target[3] = {0.5, 0.0, 0.0};
  double vt[3] = {0.0, 0.0, 3.0};
  double* X = (double*)malloc(t.nv * 3 * sizeof(double));
  fm_targets tg;
  fm_solve_report r;
  CHECK_OK(fm_problem_create(t.nv, &p));
  CHECK_OK(fm_problem_set_laplacian(p, mesh, NULL));
  CHECK_OK(fm_problem_add_mesh_face_constraints(p, mesh, 1.0));
  CHECK_OK(fm_problem_add_vertex_constraints(p, &v0, 1, NULL, 1000.0));
  CHECK_OK(fm_problem_add_edge_constraints(p, edge, 1, NULL, 1.0));
  CHECK_OK(fm_problem_add_ring_constraints(p, &ring, 1, NULL, 1.0));
  CHECK_OK(fm_problem_add_linear_constraint(p, terms, coef, 2, 1000.0, target, 0));
  fm_targets_default(&tg);
  tg.reference = t.V;
  tg.vertex_count = t.nv;
  tg.vertex_targets = vt;
  fm_solve_report_default(&r);
  CHECK_OK(fm_problem_solve(p, &tg, X, t.nv, NULL, NULL, &r));
  /* strong rows are nearly met */
  CHECK_NEAR(X[3 * v0 + 2], 3.0, 0.01);
  CHECK_NEAR(X[3 * 10] - X[3 * 11], 0.5, 0.01);
  CHECK_NEAR(X[3 * 10 + 1] - X[3 * 11 + 1], 0.0, 0.01);
  CHECK(r.energy_after[FM_TERM_VERTEX] > 0 && r.energy_after[FM_TERM_LINEAR] > 0);
  CHECK(r.energy_before[FM_TERM_EDGE] == 0 && r.energy_before[FM_TERM_RING] < 1e-20);
  /* clearing constraints leaves a Laplacian-only problem: singular */
  CHECK_OK(fm_problem_clear_constraints(p));
  CHECK_ERROR(fm_problem_solve(p, &tg, X, t.nv, NULL, NULL, NULL), FM_ERROR_PROCESSING,
              "component");
  /* ... unless free components are anchored */
  CHECK_OK(fm_problem_set_free_components(p, FM_FREE_COMPONENTS_ANCHOR, 1e-4));
  tg.vertex_targets = NULL;
  CHECK_OK(fm_problem_solve(p, &tg, X, t.nv, NULL, NULL, NULL));
  fm_problem_destroy(p);
  fm_mesh_destroy(mesh);
  free(X);
  trimesh_free(&t);
}

typedef struct {
  int calls;
  int cancel_at;
  char last_phase[64];
} progress_state;

static int on_progress(const char* phase, double fraction, void* user) {
  progress_state* s = (progress_state*)user;
  ++s->calls;
  strncpy(s->last_phase, phase, sizeof s->last_phase - 1);
  s->last_phase[sizeof s->last_phase - 1] = '\0';
  if (fraction < 0.0 || fraction > 1.0) return 1;
  return s->cancel_at > 0 && s->calls >= s->cancel_at;
}

static void test_problem_errors_and_cancel(void) {
  trimesh t = icosphere(2);
  fm_mesh* mesh = make_mesh(&t, NULL);
  fm_problem* p = NULL;
  fm_problem* out = (fm_problem*)0x1;
  double* X = (double*)malloc(t.nv * 3 * sizeof(double));
  double* bad = (double*)malloc(t.nv * 3 * sizeof(double));
  uint32_t v[2] = {1, 2};
  uint32_t far_v = (uint32_t)t.nv;
  double w[2] = {1.0, 1.0};
  fm_targets tg;
  fm_solver_options so;
  fm_laplacian_options lo;
  progress_state ps;
  fm_precompute_report pre;

  CHECK_ERROR(fm_problem_create(10, NULL), FM_ERROR_INVALID_ARGUMENT, "out is NULL");
  CHECK_ERROR(fm_problem_create((size_t)1 << 40, &out), FM_ERROR_INVALID_ARGUMENT, "exceed");
  CHECK(out == NULL);
  CHECK_OK(fm_problem_create(t.nv, &p));
  CHECK_ERROR(fm_problem_set_laplacian(NULL, mesh, NULL), FM_ERROR_INVALID_ARGUMENT,
              "problem is NULL");
  CHECK_ERROR(fm_problem_set_laplacian(p, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "mesh is NULL");
  CHECK_ERROR(fm_problem_add_ring_constraints(p, v, 1, NULL, 1.0), FM_ERROR_INVALID_ARGUMENT,
              "set a Laplacian first");
  CHECK_OK(fm_problem_set_laplacian(p, mesh, NULL));
  CHECK_ERROR(fm_problem_add_vertex_constraints(p, &far_v, 1, NULL, 1.0), FM_ERROR_INVALID_ARGUMENT,
              "references vertex 162");
  CHECK_ERROR(fm_problem_add_vertex_constraints(p, NULL, 1, NULL, 1.0), FM_ERROR_INVALID_ARGUMENT,
              "vertex is NULL");
  CHECK_ERROR(fm_problem_add_vertex_constraints(p, v, 1, NULL, NAN), FM_ERROR_INVALID_ARGUMENT,
              "not finite");
  w[1] = -2.0;
  CHECK_ERROR(fm_problem_add_vertex_constraints(p, v, 2, w, 1.0), FM_ERROR_INVALID_ARGUMENT,
              "weight 1 is negative");
  {
    uint32_t tri[3] = {0, 1, (uint32_t)t.nv + 5};
    CHECK_ERROR(fm_problem_add_face_constraints(p, tri, 1, NULL, 1.0), FM_ERROR_INVALID_ARGUMENT,
                "triangle corner 2 references vertex 167");
    CHECK_ERROR(fm_problem_add_edge_constraints(p, tri + 1, 1, NULL, 1.0),
                FM_ERROR_INVALID_ARGUMENT, "edge end 1 references vertex 167");
  }
  CHECK_OK(fm_problem_add_edge_constraints(p, &far_v, 0, NULL, 1.0)); /* nothing to add */
  CHECK_ERROR(fm_problem_add_linear_constraint(p, v, NULL, 2, 1.0, NULL, 0),
              FM_ERROR_INVALID_ARGUMENT, "coefficients is NULL");
  CHECK_ERROR(fm_problem_add_linear_constraint(p, v, w, 0, 1.0, NULL, 0), FM_ERROR_INVALID_ARGUMENT,
              "needs terms");
  CHECK_ERROR(fm_problem_add_pins(p, &far_v, 1), FM_ERROR_INVALID_ARGUMENT, "references vertex");
  {
    uint32_t twice[2] = {4, 4};
    CHECK_ERROR(fm_problem_add_pins(p, twice, 2), FM_ERROR_INVALID_ARGUMENT, "pinned twice");
  }
  CHECK_ERROR(fm_problem_set_laplacian_weights(p, w, 2), FM_ERROR_INVALID_ARGUMENT,
              "2 weights for 162");
  CHECK_ERROR(fm_problem_set_free_components(p, (fm_free_components)5, 1.0),
              FM_ERROR_INVALID_ARGUMENT, "unknown mode");
  CHECK_ERROR(fm_problem_set_free_components(p, FM_FREE_COMPONENTS_ANCHOR, 0.0),
              FM_ERROR_INVALID_ARGUMENT, "anchor_weight");

  /* options structs: bad size, bad values */
  fm_solver_options_default(&so);
  so.size = 3;
  CHECK_ERROR(fm_problem_set_solver_options(p, &so), FM_ERROR_INVALID_ARGUMENT,
              "solver options has size 3");
  fm_solver_options_default(&so);
  so.backend = 42;
  CHECK_ERROR(fm_problem_set_solver_options(p, &so), FM_ERROR_INVALID_ARGUMENT,
              "unknown solver backend 42");
  fm_solver_options_default(&so);
  so.cg_tolerance = -1;
  CHECK_ERROR(fm_problem_set_solver_options(p, &so), FM_ERROR_INVALID_ARGUMENT, "cg_tolerance");
  fm_laplacian_options_default(&lo);
  lo.weights = 9;
  CHECK_ERROR(fm_problem_set_laplacian(p, mesh, &lo), FM_ERROR_INVALID_ARGUMENT,
              "unknown Laplacian weights 9");
  lo.size = 0;
  CHECK_ERROR(fm_problem_set_laplacian(p, mesh, &lo), FM_ERROR_INVALID_ARGUMENT, "size 0");
  CHECK_ERROR(fm_solver_options_init(&so, 1), FM_ERROR_INVALID_ARGUMENT, "struct_size 1");

  /* solving: targets checked */
  CHECK_OK(fm_problem_add_mesh_face_constraints(p, mesh, 0.3));
  fm_targets_default(&tg);
  tg.reference = t.V;
  tg.vertex_count = t.nv - 1;
  CHECK_ERROR(fm_problem_solve(p, &tg, X, t.nv, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "targets.vertex_count is 161");
  tg.vertex_count = t.nv;
  CHECK_ERROR(fm_problem_solve(p, NULL, X, t.nv, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "targets is NULL");
  CHECK_ERROR(fm_problem_solve(p, &tg, NULL, t.nv, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "out is NULL");
  CHECK_ERROR(fm_problem_solve(p, &tg, X, t.nv - 1, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "room for 161, 162 needed");
  CHECK_ERROR(fm_problem_solve(NULL, &tg, X, t.nv, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "problem is NULL");
  tg.size = 2;
  CHECK_ERROR(fm_problem_solve(p, &tg, X, t.nv, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "targets has size 2");
  fm_targets_default(&tg);
  tg.vertex_count = t.nv;
  CHECK_ERROR(fm_problem_solve(p, &tg, X, t.nv, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "targets.reference is NULL");
  memcpy(bad, t.V, t.nv * 3 * sizeof(double));
  bad[3 * 17 + 1] = NAN;
  tg.reference = bad;
  CHECK_ERROR(fm_problem_solve(p, &tg, X, t.nv, NULL, NULL, NULL), FM_ERROR_INPUT,
              "reference position of vertex 17 is not finite");

  /* cancel from the progress callback, at each reported phase in turn; the
   * problem stays usable afterwards */
  tg.reference = t.V;
  memset(&ps, 0, sizeof ps);
  CHECK_OK(fm_problem_solve(p, &tg, X, t.nv, on_progress, &ps, NULL));
  CHECK(ps.calls >= 4);
  CHECK(strcmp(ps.last_phase, "solve") == 0);
  {
    int total = ps.calls, at;
    for (at = 1; at <= total; ++at) {
      fm_problem* q = fairing_problem(mesh, t.nv, 0.3);
      memset(&ps, 0, sizeof ps);
      ps.cancel_at = at;
      CHECK_ERROR(fm_problem_solve(q, &tg, X, t.nv, on_progress, &ps, NULL), FM_ERROR_CANCELLED,
                  "cancelled");
      CHECK(ps.calls == at || ps.calls > at); /* stops at the next check */
      CHECK_OK(fm_problem_solve(q, &tg, X, t.nv, NULL, NULL, NULL));
      fm_precompute_report_default(&pre);
      CHECK_OK(fm_problem_get_precompute_report(q, &pre));
      CHECK(pre.factorizations >= 1);
      fm_problem_destroy(q);
    }
  }
  memset(&ps, 0, sizeof ps);
  ps.cancel_at = 1;
  CHECK_OK(fm_problem_precompute(p, on_progress, &ps, NULL));
  CHECK(ps.calls == 0); /* already factored: no work, no callback */

  fm_problem_destroy(p);
  fm_problem_destroy(NULL);
  fm_mesh_destroy(mesh);
  free(X);
  free(bad);
  trimesh_free(&t);
}

#ifdef HAVE_PTHREAD
typedef struct {
  const trimesh* t;
  const double* noisy;
  double* out;
  fm_status status;
  char message[256];
  int fail_first;
} worker_args;

static void* worker(void* arg) {
  worker_args* a = (worker_args*)arg;
  fm_mesh* mesh = NULL;
  fm_problem* p = NULL;
  fm_targets tg;
  double dummy[3];
  if (a->fail_first) {
    /* a failure in this thread must not show in another thread's message */
    fm_mesh_get_positions(NULL, dummy, 1);
  }
  a->status = fm_mesh_create(a->noisy, a->t->nv, NULL, a->t->nf, a->t->F, 3 * a->t->nf, &mesh);
  if (a->status == FM_OK) a->status = fm_problem_create(a->t->nv, &p);
  if (a->status == FM_OK) a->status = fm_problem_set_laplacian(p, mesh, NULL);
  if (a->status == FM_OK) a->status = fm_problem_add_mesh_face_constraints(p, mesh, 0.3);
  fm_targets_default(&tg);
  tg.reference = a->noisy;
  tg.vertex_count = a->t->nv;
  if (a->status == FM_OK) a->status = fm_problem_solve(p, &tg, a->out, a->t->nv, NULL, NULL, NULL);
  strncpy(a->message, fm_last_error_message(), sizeof a->message - 1);
  a->message[sizeof a->message - 1] = '\0';
  fm_problem_destroy(p);
  fm_mesh_destroy(mesh);
  return NULL;
}
#endif

/* Separate handles in separate threads give the sequential results (to
 * rounding); error messages are per thread. */
static void test_threads(void) {
#ifdef HAVE_PTHREAD
  trimesh t = icosphere(3);
  double* noisy = radial_noise(t.V, t.nv, 0.05);
  worker_args args[4];
  pthread_t threads[4];
  double* sequential = (double*)malloc(t.nv * 3 * sizeof(double));
  int i;
  for (i = 0; i < 4; ++i) {
    memset(&args[i], 0, sizeof args[i]);
    args[i].t = &t;
    args[i].noisy = noisy;
    args[i].out = i == 0 ? sequential : (double*)malloc(t.nv * 3 * sizeof(double));
    args[i].fail_first = i % 2;
  }
  worker(&args[0]);
  CHECK(args[0].status == FM_OK);
  args[0].out = (double*)malloc(t.nv * 3 * sizeof(double));
  /* leave an error in the main thread: workers must not see or clear it */
  CHECK_ERROR(fm_mesh_get_positions(NULL, NULL, 0), FM_ERROR_INVALID_ARGUMENT, "mesh is NULL");
  for (i = 0; i < 4; ++i) CHECK(pthread_create(&threads[i], NULL, worker, &args[i]) == 0);
  for (i = 0; i < 4; ++i) CHECK(pthread_join(threads[i], NULL) == 0);
  for (i = 0; i < 4; ++i) {
    CHECK(args[i].status == FM_OK);
    CHECK(args[i].message[0] == '\0');
    /* Not bit-identical: concurrent CHOLMOD factorizations differ from a
     * sequential one in the last bits (METIS keeps its random state in a
     * global; with AMD ordering ~1e-15 remains through CHOLMOD/OpenBLAS;
     * the Eigen backend is bit-identical). */
    CHECK(max_abs_diff(args[i].out, sequential, t.nv * 3) <= 1e-12);
    free(args[i].out);
  }
  CHECK(strstr(fm_last_error_message(), "mesh is NULL") != NULL);
  free(sequential);
  free(noisy);
  trimesh_free(&t);
#endif
}

/* ------------------------------------------------------------ stages */

/* A stage this build lacks must say so: FM_ERROR_UNSUPPORTED with a message
 * (and the mesh untouched). Returns 1 when the stage is present. */
static int stage_present(const char* name, fm_status status) {
  if (strstr(fm_capabilities(), name) != NULL) return 1;
  ++g_checks;
  if (status != FM_ERROR_UNSUPPORTED || strstr(fm_last_error_message(), name) == NULL) {
    ++g_failures;
    fprintf(stderr, "%s: missing stage did not report FM_ERROR_UNSUPPORTED (%s: %s)\n", name,
            fm_status_string(status), fm_last_error_message());
  }
  printf("%s: not part of this build (FM_ERROR_UNSUPPORTED checked)\n", name);
  return 0;
}

/* Denoise: a noisy sphere gets closer to the clean one, locked vertices stay
 * exactly, shapes are denoised consistently, errors and cancel. */
static void test_denoise(void) {
  trimesh t = icosphere(4);
  double* noisy = radial_noise(t.V, t.nv, 0.02);
  double* X = (double*)malloc(t.nv * 3 * sizeof(double));
  double* S = (double*)malloc(t.nv * 3 * sizeof(double));
  uint8_t* locks = (uint8_t*)calloc(t.nv, 1);
  fm_mesh* mesh = make_mesh(&t, noisy);
  fm_denoise_options o;
  fm_denoise_report r;
  progress_state ps;
  size_t i;
  double e0, e1;

  if (!stage_present("denoise", fm_denoise(mesh, NULL, NULL, NULL, NULL))) {
    fm_mesh_destroy(mesh);
    free(noisy);
    free(X);
    free(S);
    free(locks);
    trimesh_free(&t);
    return;
  }
  /* a shape: the noisy sphere scaled by 2 (denoising is scale-equivariant
   * for uniform weights: the denoised shape is 2x the denoised base) */
  for (i = 0; i < t.nv * 3; ++i) S[i] = 2.0 * noisy[i];
  CHECK_OK(fm_mesh_add_shape(mesh, S, t.nv, NULL));
  fm_denoise_options_default(&o);
  CHECK(o.size == sizeof o && o.strength == 0.5 && o.lambda == 0.0 &&
        o.boundary == FM_BOUNDARY_FIXED);
  fm_denoise_report_default(&r);
  CHECK_OK(fm_denoise(mesh, &o, NULL, NULL, &r));
  CHECK_OK(fm_mesh_get_positions(mesh, X, t.nv));
  e0 = sphere_error(noisy, t.nv);
  e1 = sphere_error(X, t.nv);
  printf(
      "denoise: distance to the sphere %.5f -> %.5f (lambda %.3f, %zu corners, %zu crease edges), "
      "volume %+.3f%%, %.3f s\n",
      e0, e1, r.lambda, r.corners, r.crease_edges, 100.0 * (r.volume_after / r.volume_before - 1.0),
      r.seconds);
  CHECK(e1 < 0.5 * e0);
  CHECK(r.closed == 1 && r.shapes == 1);
  CHECK(fabs(r.volume_after / r.volume_before - 1.0) < 0.01);
  CHECK(r.max_displacement > 0 && r.max_displacement < 0.05);
  CHECK_OK(fm_mesh_get_shape(mesh, 0, S, t.nv));
  {
    double worst = 0;
    for (i = 0; i < t.nv * 3; ++i) worst = fmax(worst, fabs(S[i] - 2.0 * X[i]));
    CHECK(worst < 1e-9);
  }

  /* locked vertices (a cap) stay bit for bit, the rest is denoised */
  CHECK_OK(fm_mesh_set_positions(mesh, noisy, t.nv));
  for (i = 0; i < t.nv; ++i) locks[i] = noisy[3 * i + 2] > 0.5;
  CHECK_OK(fm_mesh_set_vertex_locks(mesh, locks, t.nv));
  CHECK_OK(fm_denoise(mesh, &o, NULL, NULL, NULL));
  CHECK_OK(fm_mesh_get_positions(mesh, X, t.nv));
  {
    int locked_same = 1, free_moved = 0;
    for (i = 0; i < t.nv; ++i) {
      const int same = memcmp(X + 3 * i, noisy + 3 * i, 3 * sizeof(double)) == 0;
      if (locks[i])
        locked_same &= same;
      else
        free_moved += !same;
    }
    CHECK(locked_same);
    CHECK(free_moved > (int)t.nv / 2);
  }
  CHECK_OK(fm_mesh_set_vertex_locks(mesh, NULL, 0));

  /* errors: the mesh is left unchanged */
  CHECK_OK(fm_mesh_set_positions(mesh, noisy, t.nv));
  o.strength = 2.0;
  CHECK_ERROR(fm_denoise(mesh, &o, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "strength");
  fm_denoise_options_default(&o);
  o.boundary = 7;
  CHECK_ERROR(fm_denoise(mesh, &o, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "unknown boundary mode 7");
  fm_denoise_options_default(&o);
  o.size = 16;
  CHECK_ERROR(fm_denoise(mesh, &o, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "options has size 16");
  fm_denoise_options_default(&o);
  r.size = 1;
  CHECK_ERROR(fm_denoise(mesh, &o, NULL, NULL, &r), FM_ERROR_INVALID_ARGUMENT, "report has size 1");
  CHECK_ERROR(fm_denoise(NULL, &o, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "mesh is NULL");
  memset(&ps, 0, sizeof ps);
  ps.cancel_at = 1;
  CHECK_ERROR(fm_denoise(mesh, &o, on_progress, &ps, NULL), FM_ERROR_CANCELLED, "cancelled");
  CHECK(ps.calls >= 1);
  CHECK_OK(fm_mesh_get_positions(mesh, X, t.nv));
  CHECK(max_abs_diff(X, noisy, t.nv * 3) == 0.0);
  /* NULL options: the defaults, same result as the first run */
  CHECK_OK(fm_denoise(mesh, NULL, NULL, NULL, NULL));
  CHECK_OK(fm_mesh_get_positions(mesh, X, t.nv));
  CHECK(sphere_error(X, t.nv) == e1);

  fm_mesh_destroy(mesh);
  free(noisy);
  free(X);
  free(S);
  free(locks);
  trimesh_free(&t);
}

/* Per-corner spherical UVs with a seam along the -x half of the xz-plane: u in
 * [0, 1) from atan2, corners of triangles straddling the cut get u + 1 where
 * needed, so a vertex on the cut has two UVs (a real seam). */
static double* sphere_corner_uvs(const double* V, const uint32_t* F, size_t nf) {
  double* uv = (double*)malloc(nf * 3 * 2 * sizeof(double));
  size_t f;
  int k;
  for (f = 0; f < nf; ++f) {
    double u[3], umax = -1, umin = 2;
    for (k = 0; k < 3; ++k) {
      const double* p = V + 3 * F[3 * f + k];
      u[k] = atan2(p[1], p[0]) / (2 * M_PI) + 0.5;
      umax = fmax(umax, u[k]);
      umin = fmin(umin, u[k]);
    }
    for (k = 0; k < 3; ++k) {
      const double* p = V + 3 * F[3 * f + k];
      if (umax - umin > 0.5 && u[k] < 0.5) u[k] += 1.0;
      uv[6 * f + 2 * k] = u[k];
      uv[6 * f + 2 * k + 1] =
          acos(fmax(-1.0, fmin(1.0, p[2] / sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])))) / M_PI;
    }
  }
  return uv;
}

/* Smallest angle of every triangle, averaged, and the minimum (degrees). */
static void min_angles(const double* V, const uint32_t* F, size_t nf, double* mean, double* worst) {
  size_t f;
  int k;
  *mean = 0;
  *worst = 180;
  for (f = 0; f < nf; ++f) {
    double m = 180;
    for (k = 0; k < 3; ++k) {
      const double* a = V + 3 * F[3 * f + k];
      const double* b = V + 3 * F[3 * f + (k + 1) % 3];
      const double* c = V + 3 * F[3 * f + (k + 2) % 3];
      double u[3], w[3], dot = 0, nu = 0, nw = 0;
      int d;
      for (d = 0; d < 3; ++d) {
        u[d] = b[d] - a[d];
        w[d] = c[d] - a[d];
        dot += u[d] * w[d];
        nu += u[d] * u[d];
        nw += w[d] * w[d];
      }
      m = fmin(m, acos(fmax(-1.0, fmin(1.0, dot / sqrt(nu * nw)))) * 180 / M_PI);
    }
    *mean += m;
    *worst = fmin(*worst, m);
  }
  *mean /= (double)nf;
}

/* Simplify: face count reached, surviving vertices keep positions, UVs and
 * shapes exactly (through the origin maps), seams are never crossed, locked
 * vertices survive, vertex data transfers. */
static void test_simplify(void) {
  trimesh t = icosphere(4);
  double* uv = sphere_corner_uvs(t.V, t.F, t.nf);
  double* S = (double*)malloc(t.nv * 3 * sizeof(double));
  double* weight = (double*)malloc(t.nv * sizeof(double));
  uint8_t* locks = (uint8_t*)calloc(t.nv, 1);
  fm_mesh* mesh = make_mesh(&t, NULL);
  fm_simplify_options o;
  fm_simplify_report r;
  fm_mesh_info info;
  size_t i, locked_count = 0;
  progress_state ps;

  if (!stage_present("simplify", fm_simplify(mesh, NULL, NULL, NULL, NULL))) {
    fm_mesh_destroy(mesh);
    free(uv);
    free(S);
    free(weight);
    free(locks);
    trimesh_free(&t);
    return;
  }
  for (i = 0; i < t.nv * 3; ++i) S[i] = 2.0 * t.V[i];
  for (i = 0; i < t.nv; ++i) {
    weight[i] = t.V[3 * i + 2];
    locks[i] = i % 97 == 0;
    locked_count += locks[i];
  }
  CHECK_OK(fm_mesh_add_uvs(mesh, uv, 3 * t.nf, FM_DOMAIN_CORNER, NULL));
  CHECK_OK(fm_mesh_add_shape(mesh, S, t.nv, NULL));
  CHECK_OK(fm_mesh_set_vertex_locks(mesh, locks, t.nv));
  fm_simplify_options_default(&o);
  CHECK(o.target == FM_SIMPLIFY_RATIO && o.ratio == 0.5 && o.lock_border == 1);
  o.ratio = 0.25;
  fm_simplify_report_default(&r);
  CHECK_OK(fm_simplify(mesh, &o, NULL, NULL, &r));
  fm_mesh_info_default(&info);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  printf(
      "simplify: %zu -> %zu faces (%zu vertices), %zu seam edges, Hausdorff %.4f of the diagonal, "
      "%.3f s\n",
      r.input_faces, r.output_faces, r.output_vertices, r.seam_edges, r.hausdorff_relative,
      r.seconds);
  CHECK(r.input_faces == 5120 && r.output_faces == info.face_count);
  CHECK(r.output_faces <= 1280 + 8 && r.output_faces >= 1280 - 8);
  CHECK(info.vertex_count == r.output_vertices && info.triangulated == 1);
  CHECK(info.connectivity_changes == 1 && info.uv_layer_count == 1 && info.shape_count == 1);
  CHECK(r.seam_edges > 0);
  CHECK(r.hausdorff_relative > 0 && r.hausdorff_relative < 0.02);
  {
    const size_t nv = info.vertex_count, nf = info.face_count;
    double* V = (double*)malloc(nv * 3 * sizeof(double));
    double* S2 = (double*)malloc(nv * 3 * sizeof(double));
    double* uv2 = (double*)malloc(nf * 3 * 2 * sizeof(double));
    double* w2 = (double*)malloc(nv * sizeof(double));
    uint32_t* F = (uint32_t*)malloc(nf * 3 * sizeof(uint32_t));
    int32_t* vo = (int32_t*)malloc(nv * sizeof(int32_t));
    int32_t* fo = (int32_t*)malloc(nf * sizeof(int32_t));
    int32_t* co = (int32_t*)malloc(nf * 3 * sizeof(int32_t));
    int ok_pos = 1, ok_shape = 1, ok_uv = 1, ok_span = 1, ok_w = 1, ok_faces = 1,
        ok_corner_vertex = 1;
    size_t kept_locked = 0;
    double input_span = 0;
    for (i = 0; i < t.nf; ++i) {
      const double a = fmin(uv[6 * i], fmin(uv[6 * i + 2], uv[6 * i + 4]));
      const double b = fmax(uv[6 * i], fmax(uv[6 * i + 2], uv[6 * i + 4]));
      input_span = fmax(input_span, b - a);
    }
    CHECK_OK(fm_mesh_get_positions(mesh, V, nv));
    CHECK_OK(fm_mesh_get_shape(mesh, 0, S2, nv));
    CHECK_OK(fm_mesh_get_uvs(mesh, 0, uv2, nf * 3));
    CHECK_OK(fm_mesh_get_faces(mesh, NULL, 0, F, nf * 3));
    CHECK_OK(fm_mesh_get_vertex_origin(mesh, vo, nv));
    CHECK_OK(fm_mesh_get_face_origin(mesh, fo, nf));
    CHECK_OK(fm_mesh_get_corner_origin(mesh, co, nf * 3));
    CHECK_OK(fm_mesh_transfer_vertex_data(mesh, weight, t.nv, 1, w2, nv));
    for (i = 0; i < nv; ++i) {
      CHECK(vo[i] >= 0 && (size_t)vo[i] < t.nv);
      ok_pos &= memcmp(V + 3 * i, t.V + 3 * vo[i], 3 * sizeof(double)) == 0;
      ok_shape &= memcmp(S2 + 3 * i, S + 3 * vo[i], 3 * sizeof(double)) == 0;
      ok_w &= w2[i] == weight[vo[i]];
      kept_locked += locks[vo[i]];
    }
    for (i = 0; i < nf; ++i) {
      double umin = 2, umax = -1;
      int k;
      ok_faces &= fo[i] >= 0 && (size_t)fo[i] < t.nf;
      for (k = 0; k < 3; ++k) {
        const int32_t c = co[3 * i + k];
        ok_uv &= c >= 0 && memcmp(uv2 + 2 * (3 * i + k), uv + 2 * c, 2 * sizeof(double)) == 0;
        /* the corner carries data of a corner of the same vertex */
        ok_corner_vertex &= c >= 0 && t.F[c] == (uint32_t)vo[F[3 * i + k]];
        umin = fmin(umin, uv2[2 * (3 * i + k)]);
        umax = fmax(umax, uv2[2 * (3 * i + k)]);
      }
      /* no triangle spans more of u than the input triangles do: none was
       * collapsed across the seam */
      ok_span &= umax - umin <= input_span;
    }
    CHECK(ok_pos);
    CHECK(ok_shape);
    CHECK(ok_uv);
    CHECK(ok_corner_vertex);
    CHECK(ok_span);
    CHECK(ok_w);
    CHECK(ok_faces);
    CHECK(kept_locked == locked_count);
    free(V);
    free(S2);
    free(uv2);
    free(w2);
    free(F);
    free(vo);
    free(fo);
    free(co);
  }
  /* errors leave the mesh unchanged */
  fm_simplify_options_default(&o);
  o.ratio = 0.0;
  CHECK_ERROR(fm_simplify(mesh, &o, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "ratio");
  fm_simplify_options_default(&o);
  o.target = 9;
  CHECK_ERROR(fm_simplify(mesh, &o, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "unknown simplify target 9");
  memset(&ps, 0, sizeof ps);
  ps.cancel_at = 1;
  fm_simplify_options_default(&o);
  CHECK_ERROR(fm_simplify(mesh, &o, on_progress, &ps, NULL), FM_ERROR_CANCELLED, "cancelled");
  {
    fm_mesh_info after;
    fm_mesh_info_default(&after);
    CHECK_OK(fm_mesh_get_info(mesh, &after));
    CHECK(after.face_count == info.face_count && after.connectivity_changes == 1);
  }
  fm_mesh_destroy(mesh);
  free(uv);
  free(S);
  free(weight);
  free(locks);
  trimesh_free(&t);
}

/* Improve after simplify: better triangles, still on the sphere, UVs
 * re-evaluated at the moved vertices, locked vertices exact. */
static void test_improve(void) {
  trimesh t = icosphere(4);
  double* uv = sphere_corner_uvs(t.V, t.F, t.nf);
  fm_mesh* mesh = make_mesh(&t, NULL);
  fm_mesh* dense = NULL;
  fm_simplify_options so;
  fm_improve_options o;
  fm_improve_report r;
  fm_mesh_info info;
  size_t nv, nf, i;
  double *V0, *V1, *uv0, *uv1, *S1;
  uint32_t* F;
  uint8_t* locks;
  double mean0, worst0, mean1, worst1;

  if (!stage_present("improve", fm_improve(mesh, NULL, NULL, NULL, NULL, NULL)) ||
      !stage_present("simplify", fm_simplify(mesh, NULL, NULL, NULL, NULL))) {
    fm_mesh_destroy(mesh);
    free(uv);
    trimesh_free(&t);
    return;
  }
  CHECK_OK(fm_mesh_add_uvs(mesh, uv, 3 * t.nf, FM_DOMAIN_CORNER, NULL));
  CHECK_OK(fm_mesh_clone(mesh, &dense));
  fm_simplify_options_default(&so);
  so.ratio = 0.2;
  CHECK_OK(fm_simplify(mesh, &so, NULL, NULL, NULL));
  fm_mesh_info_default(&info);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  nv = info.vertex_count;
  nf = info.face_count;
  V0 = (double*)malloc(nv * 3 * sizeof(double));
  V1 = (double*)malloc(nv * 3 * sizeof(double));
  S1 = (double*)malloc(nv * 3 * sizeof(double));
  uv0 = (double*)malloc(nf * 3 * 2 * sizeof(double));
  uv1 = (double*)malloc(nf * 3 * 2 * sizeof(double));
  F = (uint32_t*)malloc(nf * 3 * sizeof(uint32_t));
  locks = (uint8_t*)calloc(nv, 1);
  CHECK_OK(fm_mesh_get_positions(mesh, V0, nv));
  CHECK_OK(fm_mesh_get_faces(mesh, NULL, 0, F, nf * 3));
  CHECK_OK(fm_mesh_get_uvs(mesh, 0, uv0, nf * 3));
  for (i = 0; i < nv * 3; ++i) S1[i] = 2.0 * V0[i];
  CHECK_OK(fm_mesh_add_shape(mesh, S1, nv, NULL));
  for (i = 0; i < nv; ++i) locks[i] = V0[3 * i + 2] > 0.8;
  CHECK_OK(fm_mesh_set_vertex_locks(mesh, locks, nv));
  min_angles(V0, F, nf, &mean0, &worst0);

  fm_improve_options_default(&o);
  CHECK(o.shape == FM_SHAPE_COTANGENT && o.fidelity == 0.1 &&
        o.projection == FM_PROJECTION_PROJECT);
  fm_improve_report_default(&r);
  CHECK_OK(fm_improve(mesh, dense, &o, NULL, NULL, &r));
  CHECK_OK(fm_mesh_get_positions(mesh, V1, nv));
  CHECK_OK(fm_mesh_get_uvs(mesh, 0, uv1, nf * 3));
  CHECK_OK(fm_mesh_get_shape(mesh, 0, S1, nv));
  min_angles(V1, F, nf, &mean1, &worst1);
  printf(
      "improve: min angle mean %.2f -> %.2f, worst %.2f -> %.2f degrees; moved mean %.4f max %.4f; "
      "error %.5f -> %.5f, %.3f s\n",
      mean0, mean1, worst0, worst1, r.displacement_mean, r.displacement_max, r.input_error,
      r.output_error, r.seconds);
  CHECK(mean1 > mean0 + 1.0);
  CHECK(r.bad_faces_final == 0);
  CHECK(r.displacement_max > 0);
  CHECK(sphere_error(V1, nv) < 0.01);
  {
    int locked_same = 1;
    double uv_err = 0, stale_err = 0, shape_err = 0;
    size_t moved = 0, f;
    int k;
    for (i = 0; i < nv; ++i)
      if (locks[i]) locked_same &= memcmp(V1 + 3 * i, V0 + 3 * i, 3 * sizeof(double)) == 0;
    CHECK(locked_same);
    /* UVs of moved corners follow the surface: compare with the spherical
     * coordinates of the new position (away from the seam and the poles) */
    for (f = 0; f < nf; ++f)
      for (k = 0; k < 3; ++k) {
        const uint32_t v = F[3 * f + k];
        const double* p = V1 + 3 * v;
        double u = atan2(p[1], p[0]) / (2 * M_PI) + 0.5, w;
        if (memcmp(p, V0 + 3 * v, 3 * sizeof(double)) == 0) continue;
        if (fabs(p[2]) > 0.9 || fabs(p[1]) < 0.2) continue;
        w = acos(p[2] / sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])) / M_PI;
        uv_err =
            fmax(uv_err, fmax(fabs(uv1[2 * (3 * f + k)] - u), fabs(uv1[2 * (3 * f + k) + 1] - w)));
        stale_err = fmax(stale_err,
                         fmax(fabs(uv0[2 * (3 * f + k)] - u), fabs(uv0[2 * (3 * f + k) + 1] - w)));
        ++moved;
      }
    for (i = 0; i < nv * 3; ++i) shape_err = fmax(shape_err, fabs(S1[i] - 2.0 * V1[i]));
    printf(
        "improve: %zu moved corners, UV error %.2e (UVs left unchanged: %.2e), shape error %.2e\n",
        moved, uv_err, stale_err, shape_err);
    CHECK(moved > 100);
    /* interpolated on the input triangles: the error of a linear UV map on
     * them, far below that of UVs left at the old positions */
    CHECK(uv_err < 5e-3 && uv_err < 0.25 * stale_err);
    CHECK(shape_err < 2e-2);
  }
  /* errors */
  fm_improve_options_default(&o);
  o.projection = 5;
  CHECK_ERROR(fm_improve(mesh, NULL, &o, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "unknown projection 5");
  fm_improve_options_default(&o);
  o.fidelity = -1;
  CHECK_ERROR(fm_improve(mesh, NULL, &o, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "fidelity");

  fm_mesh_destroy(mesh);
  fm_mesh_destroy(dense);
  free(uv);
  free(V0);
  free(V1);
  free(S1);
  free(uv0);
  free(uv1);
  free(F);
  free(locks);
  trimesh_free(&t);
}

/* ------------------------------------------------------------ main */

typedef struct {
  const char* name;
  void (*run)(void);
} test_case;

static const test_case g_tests[] = {
    {"version", test_version},
    {"mesh_roundtrip", test_mesh_roundtrip},
    {"polygons", test_polygons_and_corner_normals},
    {"mesh_errors", test_mesh_errors},
    {"fairing", test_fairing_reduces_noise},
    {"pins_multi_solve", test_pins_and_multi_solve},
    {"constraint_kinds", test_constraint_kinds},
    {"problem_errors", test_problem_errors_and_cancel},
    {"threads", test_threads},
    {"denoise", test_denoise},
    {"simplify", test_simplify},
    {"improve", test_improve},
};

int main(int argc, char** argv) {
  size_t i, n = sizeof g_tests / sizeof g_tests[0];
  int a, ran = 0;
  for (i = 0; i < n; ++i) {
    int selected = argc == 1;
    for (a = 1; a < argc; ++a) selected |= strcmp(argv[a], g_tests[i].name) == 0;
    if (!selected) continue;
    printf("[%s]\n", g_tests[i].name);
    g_tests[i].run();
    ++ran;
  }
  if (ran == 0) {
    fprintf(stderr, "no test matches; tests:");
    for (i = 0; i < n; ++i) fprintf(stderr, " %s", g_tests[i].name);
    fprintf(stderr, "\n");
    return 2;
  }
  printf("%d checks, %d failures\n", g_checks, g_failures);
  return g_failures == 0 ? 0 : 1;
}
