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

/* A host stage: scales positions by `factor` along `axis` (x, y, z or all);
 * with fail=true it fails with FM_ERROR_INPUT. */
static fm_status scale_stage(fm_mesh* mesh, const fm_stage_args* args, void* user_data) {
  fm_mesh_info info;
  double factor = 0, *V;
  const char* axis = NULL;
  int32_t fail = 0;
  size_t i;
  int k;
  fm_status s;
  ++*(int*)user_data;
  if ((s = fm_stage_get_number(args, "factor", &factor)) != FM_OK) return s;
  if ((s = fm_stage_get_string(args, "axis", &axis)) != FM_OK) return s;
  if ((s = fm_stage_get_bool(args, "fail", &fail)) != FM_OK) return s;
  if (fail) {
    fm_stage_set_error(args, "test_scale: asked to fail");
    return FM_ERROR_INPUT;
  }
  if ((s = fm_stage_report_progress(args, "scaling", 0.5)) != FM_OK) return s;
  fm_mesh_info_default(&info);
  fm_mesh_get_info(mesh, &info);
  V = (double*)malloc(info.vertex_count * 3 * sizeof(double));
  fm_mesh_get_positions(mesh, V, info.vertex_count);
  for (i = 0; i < info.vertex_count; ++i)
    for (k = 0; k < 3; ++k)
      if (strcmp(axis, "all") == 0 || axis[0] - 'x' == k) V[3 * i + k] *= factor;
  s = fm_mesh_set_positions(mesh, V, info.vertex_count);
  free(V);
  if (s != FM_OK) return s;
  fm_stage_add_metric(args, "scaled_vertices", (double)info.vertex_count);
  return fm_stage_report_progress(args, "scaling", 1.0);
}

/* A host stage changing connectivity: every triangle is split 1-to-3 at its
 * centroid (the old vertices keep their exact positions). */
static fm_status split_stage(fm_mesh* mesh, const fm_stage_args* args, void* user_data) {
  fm_mesh_info info;
  double* V;
  uint32_t *F, *G;
  int32_t* groups;
  size_t i, nv, nf;
  fm_status s;
  (void)args, (void)user_data;
  fm_mesh_info_default(&info);
  fm_mesh_get_info(mesh, &info);
  nv = info.vertex_count;
  nf = info.face_count;
  if (!info.triangulated) {
    fm_stage_set_error(args, "test_split: triangles only");
    return FM_ERROR_INPUT;
  }
  V = (double*)malloc((nv + nf) * 3 * sizeof(double));
  F = (uint32_t*)malloc(nf * 3 * sizeof(uint32_t));
  G = (uint32_t*)malloc(nf * 9 * sizeof(uint32_t));
  fm_mesh_get_positions(mesh, V, nv);
  fm_mesh_get_faces(mesh, NULL, 0, F, nf * 3);
  groups = (int32_t*)malloc(nf * sizeof(int32_t));
  fm_mesh_get_face_groups(mesh, groups, nf);
  for (i = 0; i < nf; ++i) {
    uint32_t a = F[3 * i], b = F[3 * i + 1], c = F[3 * i + 2], m = (uint32_t)(nv + i);
    int k;
    for (k = 0; k < 3; ++k) V[3 * m + k] = (V[3 * a + k] + V[3 * b + k] + V[3 * c + k]) / 3.0;
    G[9 * i + 0] = a, G[9 * i + 1] = b, G[9 * i + 2] = m;
    G[9 * i + 3] = b, G[9 * i + 4] = c, G[9 * i + 5] = m;
    G[9 * i + 6] = c, G[9 * i + 7] = a, G[9 * i + 8] = m;
  }
  s = fm_mesh_set_faces(mesh, V, nv + nf, NULL, 3 * nf, G, 9 * nf);
  if (s == FM_OK) { /* each new face inherits its triangle's group */
    int32_t* g = (int32_t*)malloc(nf * 3 * sizeof(int32_t));
    CHECK(fm_mesh_get_face_groups(mesh, g, 3 * nf) == FM_OK); /* dropped by set_faces */
    for (i = 0; i < 3 * nf; ++i) CHECK(g[i] == 0);
    memcpy(g, groups, nf * sizeof(int32_t));
    for (i = nf; i-- > 0;) g[3 * i] = g[3 * i + 1] = g[3 * i + 2] = g[i];
    s = fm_mesh_set_face_groups(mesh, g, 3 * nf);
    free(g);
  }
  free(groups);
  free(V);
  free(F);
  free(G);
  return s;
}

static int g_scale_calls = 0;

static void register_test_stages(void) {
  static int done = 0;
  fm_option_spec o[3];
  fm_stage_definition d;
  if (done) return;
  done = 1;
  fm_option_spec_default(&o[0]);
  o[0].name = "factor";
  o[0].help = "scale factor";
  o[0].default_value = "2";
  o[0].min = 0;
  o[0].min_exclusive = 1;
  fm_option_spec_default(&o[1]);
  o[1].name = "axis";
  o[1].type = FM_OPTION_CHOICE;
  o[1].default_value = "all";
  o[1].choices = "x,y,z,all";
  fm_option_spec_default(&o[2]);
  o[2].name = "fail";
  o[2].type = FM_OPTION_BOOLEAN;
  o[2].default_value = "false";
  fm_stage_definition_default(&d);
  d.name = "test_scale";
  d.summary = "scales the mesh (test)";
  d.options = o;
  d.option_count = 3;
  d.run = scale_stage;
  d.user_data = &g_scale_calls;
  CHECK_OK(fm_register_stage(&d));
  fm_stage_definition_default(&d);
  d.name = "test_split";
  d.changes_connectivity = 1;
  d.run = split_stage;
  CHECK_OK(fm_register_stage(&d));
  d.name = "test_sneaky_split"; /* changes connectivity without saying so */
  d.changes_connectivity = 0;
  CHECK_OK(fm_register_stage(&d));
}

static int cancel_at_once(const char* phase, double fraction, void* user_data) {
  (void)phase, (void)fraction;
  ++*(int*)user_data;
  return 1;
}

/* Registry listing, stage info and registration errors. */
static void test_stage_registry(void) {
  size_t n0 = fm_stage_count(), i, n;
  const char* name = NULL;
  fm_stage_info info;
  fm_option_spec spec;
  fm_stage_definition d;
  fm_option_spec bad;
  int found = 0;
  register_test_stages();
  n = fm_stage_count();
  CHECK(n >= 2);
  CHECK(n0 == n || n0 + 3 == n);
  for (i = 0; i < n; ++i) {
    CHECK_OK(fm_stage_name(i, &name));
    CHECK(name != NULL && strstr(fm_capabilities(), name) != NULL);
    found += strcmp(name, "test_scale") == 0;
  }
  CHECK(found == 1);
  CHECK_ERROR(fm_stage_name(n, &name), FM_ERROR_INVALID_ARGUMENT, "does not exist");
  CHECK(strncmp(fm_capabilities(), "optimizer", 9) == 0);

  fm_stage_info_default(&info);
  CHECK_OK(fm_stage_get_info("test_scale", &info));
  CHECK(strcmp(info.name, "test_scale") == 0);
  CHECK(strcmp(info.summary, "scales the mesh (test)") == 0);
  CHECK(info.option_count == 3);
  CHECK(info.changes_connectivity == 0);
  CHECK_OK(fm_stage_get_info("test_split", &info));
  CHECK(info.changes_connectivity == 1 && info.option_count == 0);
  CHECK_ERROR(fm_stage_get_info("nope", &info), FM_ERROR_UNSUPPORTED, "unknown stage 'nope'");
  CHECK_ERROR(fm_stage_get_info("nope", &info), FM_ERROR_UNSUPPORTED, "test_scale");
  CHECK_ERROR(fm_stage_get_info(NULL, &info), FM_ERROR_INVALID_ARGUMENT, "stage is NULL");

  fm_option_spec_default(&spec);
  CHECK_OK(fm_stage_option("test_scale", 0, &spec));
  CHECK(strcmp(spec.name, "factor") == 0 && spec.type == FM_OPTION_NUMBER);
  CHECK(strcmp(spec.default_value, "2") == 0 && strcmp(spec.help, "scale factor") == 0);
  CHECK(spec.min == 0 && spec.min_exclusive == 1 && spec.max == HUGE_VAL);
  CHECK_OK(fm_stage_option("test_scale", 1, &spec));
  CHECK(spec.type == FM_OPTION_CHOICE && strcmp(spec.choices, "x,y,z,all") == 0);
  CHECK(strcmp(spec.default_value, "all") == 0);
  CHECK_OK(fm_stage_option("test_scale", 2, &spec));
  CHECK(spec.type == FM_OPTION_BOOLEAN && strcmp(spec.default_value, "false") == 0);
  CHECK_ERROR(fm_stage_option("test_scale", 3, &spec), FM_ERROR_INVALID_ARGUMENT, "no option 3");
  spec.size = 1;
  CHECK_ERROR(fm_stage_option("test_scale", 0, &spec), FM_ERROR_INVALID_ARGUMENT,
              "spec has size 1");

  /* registration errors */
  fm_stage_definition_default(&d);
  d.name = "test_scale";
  d.run = scale_stage;
  d.user_data = &g_scale_calls;
  CHECK_ERROR(fm_register_stage(&d), FM_ERROR_INVALID_ARGUMENT, "test_scale");
  d.name = "Bad Name";
  CHECK_ERROR(fm_register_stage(&d), FM_ERROR_INVALID_ARGUMENT, "must be lower-case");
  d.name = "test_norun";
  d.run = NULL;
  CHECK_ERROR(fm_register_stage(&d), FM_ERROR_INVALID_ARGUMENT, "run is NULL");
  d.run = scale_stage;
  fm_option_spec_default(&bad);
  bad.name = "w";
  bad.default_value = "-1";
  bad.min = 0;
  d.options = &bad;
  d.option_count = 1;
  CHECK_ERROR(fm_register_stage(&d), FM_ERROR_INVALID_ARGUMENT, "w");
  bad.default_value = "abc";
  CHECK_ERROR(fm_register_stage(&d), FM_ERROR_INVALID_ARGUMENT, "is not a number");
  bad.default_value = "1";
  bad.type = 99;
  CHECK_ERROR(fm_register_stage(&d), FM_ERROR_INVALID_ARGUMENT, "unknown type 99");
  bad.type = FM_OPTION_CHOICE;
  CHECK_ERROR(fm_register_stage(&d), FM_ERROR_INVALID_ARGUMENT, "lists no choices");
  bad.type = FM_OPTION_NUMBER;
  bad.default_value = NULL;
  CHECK_ERROR(fm_register_stage(&d), FM_ERROR_INVALID_ARGUMENT, "has no default_value");
  d.options = NULL;
  CHECK_ERROR(fm_register_stage(&d), FM_ERROR_INVALID_ARGUMENT, "options is NULL");
  CHECK_ERROR(fm_register_stage(NULL), FM_ERROR_INVALID_ARGUMENT, "definition is NULL");
  CHECK(fm_stage_count() == n);
}

/* fm_run_stage on a stage that keeps connectivity: exact results, UVs, shapes,
 * locks and face groups kept, every error path leaves the mesh unchanged. */
static void test_run_stage(void) {
  trimesh t = icosphere(2);
  fm_mesh* mesh;
  double *uv, *uv_out, *shape, *shape_out, *out, *expect, metric = 0;
  size_t i, length = 0, nc;
  int32_t* groups;
  uint8_t* locks;
  char small[4], *report;
  int cancel_calls = 0, calls_before;
  fm_mesh_info info;
  register_test_stages();
  mesh = make_mesh(&t, NULL);
  nc = 3 * t.nf;
  /* a per-corner UV layer with seams (u depends on the face), a vertex UV
   * layer, a shape, two face groups and one locked vertex */
  uv = (double*)malloc(nc * 2 * sizeof(double));
  for (i = 0; i < nc; ++i) {
    uv[2 * i] = (double)(i / 3 % 7) + 0.25 * (double)(i % 3);
    uv[2 * i + 1] = t.V[3 * t.F[i] + 1];
  }
  CHECK_OK(fm_mesh_add_uvs(mesh, uv, nc, FM_DOMAIN_CORNER, NULL));
  CHECK_OK(fm_mesh_add_uvs(mesh, t.V, t.nv, FM_DOMAIN_VERTEX, NULL)); /* t.V read as 2-vectors */
  shape = (double*)malloc(t.nv * 3 * sizeof(double));
  for (i = 0; i < t.nv * 3; ++i) shape[i] = t.V[i] + (i % 3 == 2 ? 0.5 : 0.0);
  CHECK_OK(fm_mesh_add_shape(mesh, shape, t.nv, NULL));
  groups = (int32_t*)malloc(t.nf * sizeof(int32_t));
  for (i = 0; i < t.nf; ++i) groups[i] = i < t.nf / 2 ? 7 : 3;
  CHECK_OK(fm_mesh_set_face_groups(mesh, groups, t.nf));
  locks = (uint8_t*)calloc(t.nv, 1);
  locks[5] = 1;
  CHECK_OK(fm_mesh_set_vertex_locks(mesh, locks, t.nv));

  /* before any run the report is empty */
  CHECK_OK(fm_mesh_get_stage_report(mesh, NULL, 0, &length));
  CHECK(length == 0);

  calls_before = g_scale_calls;
  CHECK_OK(fm_run_stage(mesh, "test_scale", " factor = 3 , axis=all", NULL, NULL));
  CHECK(g_scale_calls == calls_before + 1);
  out = (double*)malloc(t.nv * 3 * sizeof(double));
  expect = (double*)malloc(t.nv * 3 * sizeof(double));
  CHECK_OK(fm_mesh_get_positions(mesh, out, t.nv));
  for (i = 0; i < t.nv * 3; ++i) expect[i] = i / 3 == 5 ? t.V[i] : 3.0 * t.V[i];
  CHECK(max_abs_diff(out, expect, t.nv * 3) == 0.0); /* exact, locked vertex 5 kept */
  fm_mesh_info_default(&info);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  CHECK(info.vertex_count == t.nv && info.face_count == t.nf && info.uv_layer_count == 2);
  CHECK(info.shape_count == 1 && info.connectivity_changes == 0);
  uv_out = (double*)malloc(nc * 2 * sizeof(double));
  CHECK_OK(fm_mesh_get_uvs(mesh, 0, uv_out, nc));
  CHECK(max_abs_diff(uv_out, uv, nc * 2) == 0.0);
  CHECK_OK(fm_mesh_get_uvs(mesh, 1, uv_out, t.nv));
  for (i = 0; i < t.nv; ++i) {
    CHECK(uv_out[2 * i] == t.V[2 * i] && uv_out[2 * i + 1] == t.V[2 * i + 1]);
  }
  /* shapes are absolute positions in an fm_mesh: the host stage moved only
   * the base, so the shape stays where it was (through its displacement) */
  shape_out = (double*)malloc(t.nv * 3 * sizeof(double));
  CHECK_OK(fm_mesh_get_shape(mesh, 0, shape_out, t.nv));
  CHECK(max_abs_diff(shape_out, shape, t.nv * 3) <= 1e-15);
  /* report and metric */
  CHECK_OK(fm_mesh_get_stage_metric(mesh, "scaled_vertices", &metric));
  CHECK(metric == (double)t.nv);
  CHECK_ERROR(fm_mesh_get_stage_metric(mesh, "nope", &metric), FM_ERROR_INVALID_ARGUMENT,
              "no metric 'nope'");
  CHECK_OK(fm_mesh_get_stage_report(mesh, NULL, 0, &length));
  CHECK(length > 20);
  report = (char*)malloc(length + 1);
  CHECK_OK(fm_mesh_get_stage_report(mesh, report, length + 1, NULL));
  CHECK(strlen(report) == length);
  CHECK(strstr(report, "\"stage\":\"test_scale\"") != NULL);
  CHECK(strstr(report, "\"scaled_vertices\":") != NULL);
  CHECK_ERROR(fm_mesh_get_stage_report(mesh, small, sizeof small, NULL), FM_ERROR_INVALID_ARGUMENT,
              "has room for 4");
  free(report);

  /* one axis; defaults (factor 2) */
  CHECK_OK(fm_run_stage(mesh, "test_scale", "axis=y", NULL, NULL));
  CHECK_OK(fm_mesh_get_positions(mesh, expect, t.nv));
  for (i = 0; i < t.nv * 3; ++i)
    if (i / 3 != 5) CHECK(expect[i] == (i % 3 == 1 ? 2.0 : 1.0) * out[i]);

  /* errors: the mesh is unchanged after each */
  memcpy(out, expect, t.nv * 3 * sizeof(double));
  calls_before = g_scale_calls;
  CHECK_ERROR(fm_run_stage(mesh, "denoise_typo", NULL, NULL, NULL), FM_ERROR_UNSUPPORTED,
              "unknown stage 'denoise_typo'");
  CHECK_ERROR(fm_run_stage(mesh, "test_scale", "factor=-1", NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "factor");
  CHECK_ERROR(fm_run_stage(mesh, "test_scale", "factor=abc", NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "factor");
  CHECK_ERROR(fm_run_stage(mesh, "test_scale", "nope=1", NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "unknown option 'nope' (accepted: factor, axis, fail)");
  CHECK_ERROR(fm_run_stage(mesh, "test_scale", "factor", NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "expected name=value");
  CHECK_ERROR(fm_run_stage(mesh, "test_scale", "factor=1,factor=2", NULL, NULL),
              FM_ERROR_INVALID_ARGUMENT, "given twice");
  CHECK_ERROR(fm_run_stage(mesh, "test_scale", "axis=w", NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "axis");
  CHECK(g_scale_calls == calls_before); /* options are checked before the stage runs */
  CHECK_ERROR(fm_run_stage(mesh, "test_scale", "fail=yes", NULL, NULL), FM_ERROR_INPUT,
              "test_scale: asked to fail");
  CHECK_ERROR(fm_run_stage(mesh, "test_scale", NULL, cancel_at_once, &cancel_calls),
              FM_ERROR_CANCELLED, "");
  CHECK(cancel_calls >= 1);
  CHECK_ERROR(fm_run_stage(NULL, "test_scale", NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "mesh is NULL");
  CHECK_ERROR(fm_run_stage(mesh, NULL, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "stage is NULL");
  /* a stage that changes connectivity without saying so is an error */
  CHECK_ERROR(fm_run_stage(mesh, "test_sneaky_split", NULL, NULL, NULL), FM_ERROR_PROCESSING,
              "changed the connectivity but was registered without");
  CHECK_OK(fm_mesh_get_positions(mesh, expect, t.nv));
  CHECK(max_abs_diff(out, expect, t.nv * 3) == 0.0);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  CHECK(info.connectivity_changes == 0);

  free(uv);
  free(uv_out);
  free(shape);
  free(shape_out);
  free(out);
  free(expect);
  free(groups);
  free(locks);
  fm_mesh_destroy(mesh);
  trimesh_free(&t);
}

/* fm_run_stage on a stage that changes connectivity: the mesh is rebuilt,
 * vertices at unchanged positions keep their origin, lock, shape offset and
 * transferred data. */
static void test_run_stage_connectivity(void) {
  trimesh t = icosphere(1);
  fm_mesh* mesh;
  fm_mesh_info info;
  double *V, *shape, *S, *data, *moved;
  uint32_t* F;
  int32_t* origin;
  uint8_t* locks;
  size_t i, traced = 0, nv, nf;
  register_test_stages();
  mesh = make_mesh(&t, NULL);
  shape = (double*)malloc(t.nv * 3 * sizeof(double));
  for (i = 0; i < t.nv * 3; ++i) shape[i] = 2.0 * t.V[i];
  CHECK_OK(fm_mesh_add_shape(mesh, shape, t.nv, NULL));
  locks = (uint8_t*)calloc(t.nv, 1);
  locks[0] = locks[7] = 1;
  CHECK_OK(fm_mesh_set_vertex_locks(mesh, locks, t.nv));
  {
    int32_t* g = (int32_t*)malloc(t.nf * sizeof(int32_t));
    for (i = 0; i < t.nf; ++i) g[i] = i % 4 == 0 ? 4 : 9; /* 20 of 80 faces in group 4 */
    CHECK_OK(fm_mesh_set_face_groups(mesh, g, t.nf));
    free(g);
  }
  CHECK_OK(fm_run_stage(mesh, "test_split", NULL, NULL, NULL));
  fm_mesh_info_default(&info);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  nv = info.vertex_count;
  nf = info.face_count;
  CHECK(nv == t.nv + t.nf);
  CHECK(nf == 3 * t.nf);
  CHECK(info.connectivity_changes == 1 && info.shape_count == 1 && info.has_vertex_locks);
  V = (double*)malloc(nv * 3 * sizeof(double));
  S = (double*)malloc(nv * 3 * sizeof(double));
  F = (uint32_t*)malloc(nf * 3 * sizeof(uint32_t));
  origin = (int32_t*)malloc(nv * sizeof(int32_t));
  data = (double*)malloc(nv * sizeof(double));
  CHECK_OK(fm_mesh_get_positions(mesh, V, nv));
  CHECK_OK(fm_mesh_get_shape(mesh, 0, S, nv));
  CHECK_OK(fm_mesh_get_faces(mesh, NULL, 0, F, nf * 3));
  CHECK_OK(fm_mesh_get_vertex_origin(mesh, origin, nv));
  for (i = 0; i < nv; ++i) {
    if (origin[i] >= 0) {
      const double* p = t.V + 3 * origin[i];
      ++traced;
      CHECK(V[3 * i] == p[0] && V[3 * i + 1] == p[1] && V[3 * i + 2] == p[2]);
      CHECK(S[3 * i] == 2.0 * p[0] && S[3 * i + 2] == 2.0 * p[2]); /* offset kept */
    } else {
      CHECK(S[3 * i] == V[3 * i] && S[3 * i + 2] == V[3 * i + 2]); /* new: no offset */
    }
  }
  CHECK(traced == t.nv);
  /* face groups follow the split faces: 3 x 20 in group 4, 3 x 60 in group 9 */
  {
    int32_t* g = (int32_t*)malloc(nf * sizeof(int32_t));
    size_t four = 0, nine = 0;
    CHECK_OK(fm_mesh_get_face_groups(mesh, g, nf));
    for (i = 0; i < nf; ++i) four += g[i] == 4, nine += g[i] == 9;
    CHECK(four == 3 * (t.nf / 4) && nine == 3 * (t.nf - t.nf / 4));
    CHECK_ERROR(fm_mesh_get_face_groups(mesh, g, nf - 1), FM_ERROR_INVALID_ARGUMENT,
                "has room for");
    free(g);
  }
  /* transferred per-vertex data: traced vertices get theirs, new ones 0 */
  {
    double* src = (double*)malloc(t.nv * sizeof(double));
    for (i = 0; i < t.nv; ++i) src[i] = (double)i + 1.0;
    CHECK_OK(fm_mesh_transfer_vertex_data(mesh, src, t.nv, 1, data, nv));
    for (i = 0; i < nv; ++i) CHECK(data[i] == (origin[i] >= 0 ? (double)origin[i] + 1.0 : 0.0));
    free(src);
  }
  /* locks follow the traced vertices: a later stage keeps them in place */
  moved = (double*)malloc(nv * 3 * sizeof(double));
  CHECK_OK(fm_run_stage(mesh, "test_scale", "factor=2", NULL, NULL));
  CHECK_OK(fm_mesh_get_positions(mesh, moved, nv));
  for (i = 0; i < nv; ++i) {
    int locked = origin[i] == 0 || origin[i] == 7;
    CHECK(moved[3 * i] == (locked ? 1.0 : 2.0) * V[3 * i]);
  }
  /* a polygon mesh is refused by this stage: its error comes through */
  {
    static const double Q[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    static const uint32_t sizes[] = {4}, idx[] = {0, 1, 2, 3};
    fm_mesh* quad = NULL;
    CHECK_OK(fm_mesh_create(Q, 4, sizes, 1, idx, 4, &quad));
    CHECK_ERROR(fm_run_stage(quad, "test_split", NULL, NULL, NULL), FM_ERROR_INPUT,
                "test_split: triangles only");
    fm_mesh_destroy(quad);
  }
  free(V);
  free(S);
  free(F);
  free(origin);
  free(data);
  free(moved);
  free(shape);
  free(locks);
  fm_mesh_destroy(mesh);
  trimesh_free(&t);
}

/* ------------------------------------------------------------ typed stage calls */

/* The registered default of `option` of `stage` as text ("" if missing). */
static const char* registered_default(const char* stage, const char* option) {
  fm_stage_info info;
  fm_option_spec spec;
  size_t i;
  fm_stage_info_default(&info);
  if (fm_stage_get_info(stage, &info) != FM_OK) return "";
  for (i = 0; i < info.option_count; ++i) {
    fm_option_spec_default(&spec);
    if (fm_stage_option(stage, i, &spec) == FM_OK && strcmp(spec.name, option) == 0)
      return spec.default_value;
  }
  return "";
}

static size_t g_defaults_checked = 0;

/* A number/integer/boolean member against the registered default. */
static void check_default_number(const char* stage, const char* option, double value) {
  const char* d = registered_default(stage, option);
  double expected;
  ++g_defaults_checked;
  if (strcmp(d, "true") == 0)
    expected = 1;
  else if (strcmp(d, "false") == 0)
    expected = 0;
  else
    expected = strtod(d, NULL);
  ++g_checks;
  if (d[0] == '\0' || value != expected) {
    ++g_failures;
    fprintf(stderr, "default of %s.%s: struct %.17g, registry '%s'\n", stage, option, value, d);
  }
}

/* An enumeration member: names[value] must be the registered default. */
static void check_default_choice(const char* stage, const char* option, int32_t value,
                                 const char* const* names, int count) {
  const char* d = registered_default(stage, option);
  ++g_defaults_checked;
  ++g_checks;
  if (value < 0 || value >= count || strcmp(names[value], d) != 0) {
    ++g_failures;
    fprintf(stderr, "default of %s.%s: struct %d, registry '%s'\n", stage, option, (int)value, d);
  }
}

static size_t option_count(const char* stage) {
  fm_stage_info info;
  fm_stage_info_default(&info);
  return fm_stage_get_info(stage, &info) == FM_OK ? info.option_count : 0;
}

static const char* const k_laplacian[] = {"uniform", "cotangent", "inverse_distance", "mean_value"};
static const char* const k_scheme[] = {"auto", "loop", "catmark", "bilinear"};
static const char* const k_boundary[] = {"none", "edge-only", "edge-and-corner"};

/* fm_*_options_default fills exactly the registered defaults (`fairmesh
 * stages`), every option of each stage has a member (subdivide's glTF-only
 * `creases` excepted), and the C enumerations map to the registered choices
 * in order. */
static void test_typed_defaults(void) {
  static const char* const features[] = {"auto", "off"};
  static const char* const guided[] = {"auto", "on", "off"};
  static const char* const dboundary[] = {"fixed", "free", "smooth"};
  static const char* const shape[] = {"uniform_normal", "cotangent", "zero"};
  static const char* const snormals[] = {"auto", "keep", "recompute"};
  static const char* const projection[] = {"none", "project", "project_and_resolve"};
  static const char* const mode[] = {"limit", "refined", "interpolate", "approximate"};
  static const char* const fvar[] = {"none",          "corners-only", "corners-plus1",
                                     "corners-plus2", "boundaries",   "all"};
  static const char* const crease[] = {"uniform", "chaikin"};
  static const char* const pins[] = {"hard", "soft"};
  static const char* const fairness[] = {"displacement", "position"};
  static const char* const surface[] = {"limit", "refined"};
  static const char* const output[] = {"cage", "surface"};
  fm_denoise_options d;
  fm_simplify_options s;
  fm_improve_options im;
  fm_subdivide_options sd;
  fm_fit_options f;
  size_t before;

  memset(&d, 0xAB, sizeof d);
  fm_denoise_options_default(&d);
  CHECK(d.size == sizeof d);
  before = g_defaults_checked;
  check_default_number("denoise", "strength", d.strength);
  check_default_number("denoise", "lambda", d.lambda);
  check_default_number("denoise", "mu", d.mu);
  check_default_number("denoise", "crease_weight", d.crease_weight);
  check_default_choice("denoise", "features", d.features, features, 2);
  check_default_number("denoise", "feature_angle", d.feature_angle);
  check_default_choice("denoise", "normal_guided", d.normal_guided, guided, 3);
  check_default_number("denoise", "normal_guided_iterations", d.normal_guided_iterations);
  check_default_choice("denoise", "boundary", d.boundary, dboundary, 3);
  check_default_choice("denoise", "weights", d.weights, k_laplacian, 4);
  check_default_number("denoise", "preserve_volume", d.preserve_volume);
  check_default_number("denoise", "pin_corners", d.pin_corners);
  check_default_number("denoise", "adaptive_lambda", d.adaptive_lambda);
  check_default_number("denoise", "noise_budget", d.noise_budget);
  check_default_number("denoise", "max_move", d.max_move);
  check_default_number("denoise", "fold_guard", d.fold_guard);
  check_default_number("denoise", "normal_displacement", d.normal_displacement);
  check_default_number("denoise", "tangential_limit", d.tangential_limit);
  CHECK(g_defaults_checked - before == option_count("denoise"));
  CHECK(d.strength == 0.7 && d.boundary == FM_DENOISE_BOUNDARY_FIXED); /* docs say so */

  fm_simplify_options_default(&s);
  CHECK(s.size == sizeof s);
  before = g_defaults_checked;
  check_default_number("simplify", "ratio", s.ratio);
  check_default_number("simplify", "faces", (double)s.faces);
  check_default_number("simplify", "max_error", s.max_error);
  check_default_number("simplify", "lock_border", s.lock_border);
  check_default_number("simplify", "preserve_seams", s.preserve_seams);
  check_default_number("simplify", "max_normal_deviation", s.max_normal_deviation);
  check_default_number("simplify", "min_angle", s.min_angle);
  check_default_number("simplify", "max_valence", s.max_valence);
  check_default_number("simplify", "flip_angle", s.flip_angle);
  check_default_number("simplify", "flip_tolerance", s.flip_tolerance);
  check_default_number("simplify", "flip_error_growth", s.flip_error_growth);
  check_default_number("simplify", "crease_refine", s.crease_refine);
  check_default_number("simplify", "crease_angle", s.crease_angle);
  check_default_number("simplify", "crease_aspect", s.crease_aspect);
  check_default_choice("simplify", "normals", s.normals, snormals, 3);
  check_default_number("simplify", "normal_angle", s.normal_angle);
  check_default_number("simplify", "remesh_iterations", s.remesh_iterations);
  check_default_number("simplify", "remesh_error_growth", s.remesh_error_growth);
  check_default_number("simplify", "measure_error", s.measure_error);
  check_default_number("simplify", "max_distance", s.max_distance);
  CHECK(g_defaults_checked - before == option_count("simplify"));
  CHECK(s.normals == FM_NORMALS_AUTO && s.normal_angle == 30); /* docs say so */
  CHECK(s.max_distance == 0.01);                               /* like gltfpack's */

  fm_improve_options_default(&im);
  CHECK(im.size == sizeof im);
  before = g_defaults_checked;
  check_default_choice("improve", "shape", im.shape, shape, 3);
  check_default_number("improve", "fidelity", im.fidelity);
  check_default_number("improve", "curve_fidelity", im.curve_fidelity);
  check_default_number("improve", "barycenter", im.barycenter);
  check_default_number("improve", "density", im.density);
  check_default_number("improve", "feature_angle", im.feature_angle);
  check_default_number("improve", "lock_border", im.lock_border);
  check_default_number("improve", "slide_curves", im.slide_curves);
  check_default_choice("improve", "projection", im.projection, projection, 3);
  check_default_number("improve", "max_error_growth", im.max_error_growth);
  check_default_number("improve", "max_deviation", im.max_deviation);
  check_default_number("improve", "repair_rounds", im.repair_rounds);
  check_default_choice("improve", "normals", im.normals, snormals, 3);
  check_default_number("improve", "normal_angle", im.normal_angle);
  check_default_number("improve", "polish", im.polish);
  check_default_number("improve", "polish_angle", im.polish_angle);
  check_default_number("improve", "polish_ratio", im.polish_ratio);
  CHECK(g_defaults_checked - before == option_count("improve"));

  fm_subdivide_options_default(&sd);
  CHECK(sd.size == sizeof sd);
  before = g_defaults_checked;
  check_default_number("subdivide", "levels", sd.levels);
  check_default_choice("subdivide", "scheme", sd.scheme, k_scheme, 4);
  check_default_choice("subdivide", "mode", sd.mode, mode, 4);
  check_default_choice("subdivide", "boundary", sd.boundary, k_boundary, 3);
  check_default_choice("subdivide", "fvar", sd.fvar, fvar, 6);
  check_default_choice("subdivide", "crease_method", sd.crease_method, crease, 2);
  check_default_number("subdivide", "smooth_triangles", sd.smooth_triangles);
  check_default_number("subdivide", "weld", sd.weld);
  check_default_number("subdivide", "max_faces", (double)sd.max_faces);
  check_default_choice("subdivide", "weights", sd.weights, k_laplacian, 4);
  check_default_choice("subdivide", "pins", sd.pins, pins, 2);
  check_default_number("subdivide", "control_weight", sd.control_weight);
  check_default_number("subdivide", "barycenter_weight", sd.barycenter_weight);
  check_default_number("subdivide", "reference_weight", sd.reference_weight);
  check_default_number("subdivide", "feature_curves", sd.feature_curves);
  check_default_number("subdivide", "triangulate", sd.triangulate);
  check_default_choice("subdivide", "fairness", sd.fairness, fairness, 2);
  check_default_number("subdivide", "boundary_corner_angle", sd.boundary_corner_angle);
  check_default_number("subdivide", "hard_edge_angle", sd.hard_edge_angle);
  CHECK(g_defaults_checked - before + 1 == option_count("subdivide")); /* + creases */

  fm_fit_options_default(&f);
  CHECK(f.size == sizeof f);
  before = g_defaults_checked;
  CHECK(f.target_file == NULL && strcmp(registered_default("fit", "target"), "") == 0);
  check_default_number("fit", "levels", f.levels);
  check_default_choice("fit", "scheme", f.scheme, k_scheme, 4);
  check_default_choice("fit", "boundary", f.boundary, k_boundary, 3);
  check_default_choice("fit", "surface", f.surface, surface, 2);
  check_default_number("fit", "smoothness", f.smoothness);
  check_default_number("fit", "keep_shape", f.keep_shape);
  check_default_number("fit", "iterations", f.iterations);
  check_default_number("fit", "tolerance", f.tolerance);
  check_default_number("fit", "max_distance", f.max_distance);
  check_default_choice("fit", "output", f.output, output, 2);
  check_default_number("fit", "two_sided", f.two_sided);
  check_default_number("fit", "target_weight", f.target_weight);
  check_default_number("fit", "surface_levels", f.surface_levels);
  CHECK(g_defaults_checked - before + 1 == option_count("fit")); /* + target */

  /* init errors */
  CHECK_ERROR(fm_denoise_options_init(NULL, sizeof d), FM_ERROR_INVALID_ARGUMENT,
              "options is NULL");
  CHECK_ERROR(fm_denoise_options_init(&d, 0), FM_ERROR_INVALID_ARGUMENT,
              "struct_size 0 is smaller than the size member");
  CHECK_ERROR(fm_fit_options_init(&f, 3), FM_ERROR_INVALID_ARGUMENT, "sizeof(fm_fit_options)");
}

/* Positions of a mesh (malloc'ed, #V*3). */
static double* mesh_positions(const fm_mesh* mesh, size_t* nv) {
  fm_mesh_info info;
  double* V;
  fm_mesh_info_default(&info);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  V = (double*)malloc(info.vertex_count * 3 * sizeof(double) + 1);
  CHECK_OK(fm_mesh_get_positions(mesh, V, info.vertex_count));
  if (nv) *nv = info.vertex_count;
  return V;
}

static size_t mesh_faces(const fm_mesh* mesh) {
  fm_mesh_info info;
  fm_mesh_info_default(&info);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  return info.face_count;
}

/* Mean over triangles of the smallest angle, degrees. */
static double mean_min_angle(const fm_mesh* mesh) {
  fm_mesh_info info;
  double *V, sum = 0;
  uint32_t* F;
  size_t f;
  fm_mesh_info_default(&info);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  V = mesh_positions(mesh, NULL);
  F = (uint32_t*)malloc(info.index_count * sizeof(uint32_t));
  CHECK_OK(fm_mesh_get_faces(mesh, NULL, 0, F, info.index_count));
  for (f = 0; f < info.face_count; ++f) {
    double smallest = 180;
    int k;
    for (k = 0; k < 3; ++k) {
      const double* a = V + 3 * F[3 * f + k];
      const double* b = V + 3 * F[3 * f + (k + 1) % 3];
      const double* c = V + 3 * F[3 * f + (k + 2) % 3];
      double u[3], w[3], uu = 0, ww = 0, uw = 0, angle;
      int j;
      for (j = 0; j < 3; ++j) {
        u[j] = b[j] - a[j];
        w[j] = c[j] - a[j];
        uu += u[j] * u[j];
        ww += w[j] * w[j];
        uw += u[j] * w[j];
      }
      angle = acos(uw / sqrt(uu * ww)) * 180.0 / M_PI;
      if (angle < smallest) smallest = angle;
    }
    sum += smallest;
  }
  free(V);
  free(F);
  return sum / (double)info.face_count;
}

static int g_progress_calls = 0;
static int count_progress(const char* phase, double fraction, void* user_data) {
  (void)phase;
  (void)user_data;
  CHECK(fraction >= 0.0 && fraction <= 1.0);
  ++g_progress_calls;
  return 0;
}

/* fm_denoise on a noisy sphere: the same result as fm_run_stage with the same
 * values; progress, cancellation. */
static void test_typed_denoise(void) {
  trimesh t = icosphere(3);
  double* noisy = radial_noise(t.V, t.nv, 0.03);
  fm_mesh *a = make_mesh(&t, noisy), *b = make_mesh(&t, noisy);
  fm_denoise_options o;
  double *Va, *Vb, e0 = sphere_error(noisy, t.nv), e1, metric = -1;
  size_t nv = 0;
  int cancel_calls = 0;

  g_progress_calls = 0;
  CHECK_OK(fm_denoise(a, NULL, count_progress, NULL));
  CHECK(g_progress_calls > 0);
  CHECK_OK(fm_run_stage(b, "denoise", NULL, NULL, NULL));
  Va = mesh_positions(a, &nv);
  Vb = mesh_positions(b, NULL);
  CHECK(nv == t.nv && mesh_faces(a) == t.nf);
  e1 = sphere_error(Va, nv);
  printf("  denoise: %zu vertices, distance to the sphere %.5f -> %.5f\n", nv, e0, e1);
  /* 0.50x: the noise-adaptive lambda keeps more of this coarse sphere's
   * curvature than the fixed strength mapping did (0.32x) */
  CHECK(e1 < 0.6 * e0);
  CHECK(max_abs_diff(Va, Vb, nv * 3) == 0.0); /* the same stage, bit for bit */
  CHECK_OK(fm_mesh_get_stage_metric(a, "pinned_vertices", &metric));
  CHECK(metric == 0.0); /* closed: nothing pinned by the boundary rule */
  free(Va);
  free(Vb);

  /* non-default values: again equal to the generic path with the same text */
  fm_mesh_destroy(a);
  fm_mesh_destroy(b);
  a = make_mesh(&t, noisy);
  b = make_mesh(&t, noisy);
  fm_denoise_options_default(&o);
  o.strength = 0.2;
  o.weights = FM_LAPLACIAN_COTANGENT;
  o.normal_guided = FM_DENOISE_NORMAL_GUIDED_OFF;
  o.preserve_volume = 0;
  CHECK_OK(fm_denoise(a, &o, NULL, NULL));
  CHECK_OK(fm_run_stage(b, "denoise",
                        "strength=0.2,weights=cotangent,normal_guided=off,preserve_volume=false",
                        NULL, NULL));
  Va = mesh_positions(a, NULL);
  Vb = mesh_positions(b, NULL);
  CHECK(max_abs_diff(Va, Vb, nv * 3) == 0.0);
  CHECK(max_abs_diff(Va, noisy, nv * 3) > 1e-3); /* it did move */
  CHECK(sphere_error(Va, nv) > e1);              /* weaker than the default strength */
  free(Va);

  /* cancelled: status, message, mesh unchanged */
  CHECK_ERROR(fm_denoise(b, &o, cancel_at_once, &cancel_calls), FM_ERROR_CANCELLED, "cancel");
  CHECK(cancel_calls >= 1);
  Va = mesh_positions(b, NULL);
  CHECK(max_abs_diff(Va, Vb, nv * 3) == 0.0);
  free(Va);
  free(Vb);
  fm_mesh_destroy(a);
  fm_mesh_destroy(b);
  free(noisy);
  trimesh_free(&t);
}

/* fm_simplify (face counts), fm_improve (against a reference) and
 * fm_simplify_improve (one call, improve against the pre-simplification mesh). */
static void test_typed_simplify_improve(void) {
  trimesh t = icosphere(4); /* 2562 vertices, 5120 faces */
  fm_mesh *dense = make_mesh(&t, NULL), *a, *b, *c;
  fm_simplify_options s;
  fm_improve_options im;
  double *V, angle_simplified, angle_improved, metric = 0;
  size_t nv, i, length = 0;
  char* report;

  /* a face-count target is reached exactly on a closed sphere */
  CHECK_OK(fm_mesh_clone(dense, &a));
  fm_simplify_options_default(&s);
  s.faces = 1000;
  CHECK_OK(fm_simplify(a, &s, NULL, NULL));
  CHECK(mesh_faces(a) == 1000);
  CHECK_OK(fm_mesh_get_stage_metric(a, "output_faces", &metric));
  CHECK(metric == 1000.0);
  fm_mesh_destroy(a);

  /* ratio 0.25 */
  CHECK_OK(fm_mesh_clone(dense, &a));
  fm_simplify_options_default(&s);
  s.ratio = 0.25;
  CHECK_OK(fm_simplify(a, &s, NULL, NULL));
  printf("  simplify ratio 0.25: %zu -> %zu faces\n", t.nf, mesh_faces(a));
  CHECK(mesh_faces(a) == t.nf / 4);
  angle_simplified = mean_min_angle(a);

  /* improve against the dense mesh: same connectivity, better triangles, on
   * the sphere */
  CHECK_OK(fm_mesh_clone(a, &b));
  fm_improve_options_default(&im);
  CHECK_OK(fm_improve(b, dense, &im, NULL, NULL));
  CHECK(mesh_faces(b) == t.nf / 4);
  angle_improved = mean_min_angle(b);
  V = mesh_positions(b, &nv);
  printf("  improve: mean smallest angle %.2f -> %.2f deg, distance to the sphere %.5f\n",
         angle_simplified, angle_improved, sphere_error(V, nv));
  CHECK(angle_improved > angle_simplified + 2.0);
  CHECK(sphere_error(V, nv) < 2e-3);
  free(V);
  CHECK_OK(fm_mesh_get_stage_report(b, NULL, 0, &length));
  report = (char*)malloc(length + 1);
  CHECK_OK(fm_mesh_get_stage_report(b, report, length + 1, NULL));
  CHECK(strstr(report, "\"reference\":\"reference mesh\"") != NULL);
  free(report);

  /* the combined call: one commit, same face count, improved triangles */
  CHECK_OK(fm_mesh_clone(dense, &c));
  CHECK_OK(fm_simplify_improve(c, &s, &im, NULL, NULL));
  CHECK(mesh_faces(c) == t.nf / 4);
  CHECK(mean_min_angle(c) > angle_simplified + 2.0);
  V = mesh_positions(c, &nv);
  CHECK(sphere_error(V, nv) < 2e-3);
  /* every vertex still lies near the unit sphere (error bounded) */
  for (i = 0; i < nv; ++i) {
    double r =
        sqrt(V[3 * i] * V[3 * i] + V[3 * i + 1] * V[3 * i + 1] + V[3 * i + 2] * V[3 * i + 2]);
    if (fabs(r - 1.0) > 0.01) {
      CHECK(fabs(r - 1.0) <= 0.01);
      break;
    }
  }
  free(V);
  /* its report has both stages' metrics */
  CHECK_OK(fm_mesh_get_stage_metric(c, "output_faces", &metric));
  CHECK(metric == (double)(t.nf / 4));
  CHECK_OK(fm_mesh_get_stage_metric(c, "displacement_max", &metric));
  CHECK(metric > 0.0);
  CHECK_OK(fm_mesh_get_stage_report(c, NULL, 0, &length));
  report = (char*)malloc(length + 1);
  CHECK_OK(fm_mesh_get_stage_report(c, report, length + 1, NULL));
  CHECK(strstr(report, "\"stage\":\"simplify+improve\"") != NULL);
  CHECK(strstr(report, "\"reference\":\"reference mesh\"") != NULL);
  free(report);
  /* NULL options: the defaults (ratio 0.5) */
  fm_mesh_destroy(c);
  CHECK_OK(fm_mesh_clone(dense, &c));
  CHECK_OK(fm_simplify_improve(c, NULL, NULL, NULL, NULL));
  CHECK(mesh_faces(c) == t.nf / 2);

  /* errors name the struct the bad member is in; nothing changes */
  fm_simplify_options_default(&s);
  s.ratio = 0.0;
  CHECK_ERROR(fm_simplify_improve(c, &s, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "ratio");
  fm_improve_options_default(&im);
  im.projection = 3;
  CHECK_ERROR(fm_simplify_improve(c, NULL, &im, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "fm_simplify_improve: improve->projection is 3");
  fm_simplify_options_default(&s);
  s.faces = 100;
  s.max_error = 0.01;
  CHECK_ERROR(fm_simplify(c, &s, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "give one target");
  CHECK(mesh_faces(c) == t.nf / 2);

  fm_mesh_destroy(a);
  fm_mesh_destroy(b);
  fm_mesh_destroy(c);
  fm_mesh_destroy(dense);
  trimesh_free(&t);
}

/* fm_subdivide: face and vertex counts of loop and catmark refinement. */
/* Faces of a triangle mesh (3 per face), malloc'ed. */
static uint32_t* mesh_triangles(const fm_mesh* mesh, size_t* nf) {
  uint32_t* F;
  *nf = mesh_faces(mesh);
  F = (uint32_t*)malloc(*nf * 3 * sizeof(uint32_t));
  CHECK_OK(fm_mesh_get_faces(mesh, NULL, 0, F, *nf * 3));
  return F;
}

/* Same vertex positions (bit for bit) and the same triangles. */
static int same_mesh(const fm_mesh* a, const fm_mesh* b) {
  size_t na, nb, fa, fb;
  double *Va = mesh_positions(a, &na), *Vb = mesh_positions(b, &nb);
  uint32_t *Fa = mesh_triangles(a, &fa), *Fb = mesh_triangles(b, &fb);
  int same = na == nb && fa == fb && memcmp(Va, Vb, na * 3 * sizeof(double)) == 0 &&
             memcmp(Fa, Fb, fa * 3 * sizeof(uint32_t)) == 0;
  free(Va);
  free(Vb);
  free(Fa);
  free(Fb);
  return same;
}

/* fm_run_pipeline runs a pipeline file's JSON: simplify + improve is what
 * fm_simplify_improve does (improve against the mesh before simplification),
 * a reference reaches improve alone, host stages take part; a bad pipeline
 * fails before any work and leaves the mesh as it was; fm_check_pipeline
 * gives the same verdicts without running. */
static void test_run_pipeline(void) {
  trimesh t = icosphere(4); /* 2562 vertices, 5120 faces */
  fm_mesh *dense = make_mesh(&t, NULL), *a, *b;
  fm_simplify_options s;
  fm_improve_options im;
  double metric = 0, *V;
  size_t length = 0, nv;
  char* report;
  const char* simplify_improve =
      "{\"stages\": [{\"stage\": \"simplify\", \"ratio\": 0.25}, {\"stage\": \"improve\"}]}";

  register_test_stages();

  /* the two-stage pipeline equals the combined typed call, bit for bit */
  CHECK_OK(fm_mesh_clone(dense, &a));
  CHECK_OK(fm_mesh_clone(dense, &b));
  CHECK_OK(fm_run_pipeline(a, simplify_improve, NULL, NULL, NULL));
  fm_simplify_options_default(&s);
  s.ratio = 0.25;
  fm_improve_options_default(&im);
  CHECK_OK(fm_simplify_improve(b, &s, &im, NULL, NULL));
  CHECK(mesh_faces(a) == t.nf / 4);
  CHECK(same_mesh(a, b));
  CHECK_OK(fm_mesh_get_stage_metric(a, "output_faces", &metric));
  CHECK(metric == (double)(t.nf / 4));
  CHECK_OK(fm_mesh_get_stage_report(a, NULL, 0, &length));
  report = (char*)malloc(length + 1);
  CHECK_OK(fm_mesh_get_stage_report(a, report, length + 1, NULL));
  CHECK(strstr(report, "\"stage\":\"simplify+improve\"") != NULL);
  CHECK(strstr(report, "\"reference\":\"reference mesh\"") != NULL);
  CHECK(strstr(report, "\"stages\":[") != NULL);
  free(report);

  /* improve alone with a reference: what fm_improve with it does; without
   * one it bounds the error against its own input, a different result */
  fm_mesh_destroy(b);
  CHECK_OK(fm_mesh_clone(dense, &b));
  CHECK_OK(fm_simplify(b, &s, NULL, NULL));
  fm_mesh_destroy(a);
  CHECK_OK(fm_mesh_clone(b, &a));
  CHECK_OK(fm_run_pipeline(a, "{\"stages\": [{\"stage\": \"improve\"}]}", dense, NULL, NULL));
  {
    fm_mesh* own;
    CHECK_OK(fm_mesh_clone(b, &own));
    CHECK_OK(fm_run_pipeline(own, "{\"stages\": [{\"stage\": \"improve\"}]}", NULL, NULL, NULL));
    CHECK(!same_mesh(own, a));
    fm_mesh_destroy(own);
  }
  CHECK_OK(fm_improve(b, dense, &im, NULL, NULL));
  CHECK(same_mesh(a, b));
  CHECK_OK(fm_mesh_get_stage_metric(a, "displacement_max", &metric));
  CHECK(metric > 0.0);

  /* a host stage in a pipeline: scales x by 3 after the built-in improve */
  g_scale_calls = 0;
  CHECK_OK(fm_run_pipeline(
      a, "{\"stages\": [{\"stage\": \"test_scale\", \"factor\": 3, \"axis\": \"x\"}]}", NULL, NULL,
      NULL));
  CHECK(g_scale_calls == 1);
  V = mesh_positions(a, &nv);
  {
    double *W = mesh_positions(b, &nv), worst = 0;
    size_t i;
    for (i = 0; i < nv; ++i) {
      worst = fmax(worst, fabs(V[3 * i] - 3.0 * W[3 * i]));
      worst = fmax(worst, fabs(V[3 * i + 1] - W[3 * i + 1]) + fabs(V[3 * i + 2] - W[3 * i + 2]));
    }
    CHECK(worst < 1e-12);
    free(W);
  }
  free(V);

  /* bad pipelines: the parser's message, nothing changes, no stage runs */
  fm_mesh_destroy(a);
  CHECK_OK(fm_mesh_clone(dense, &a));
  CHECK_ERROR(fm_run_pipeline(a, "{\"stages\": [", NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "fm_run_pipeline: invalid JSON");
  CHECK_ERROR(fm_run_pipeline(a, "{\"stages\": []}", NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "\"stages\" is empty");
  CHECK_ERROR(fm_run_pipeline(a, "{\"stages\": [{\"stage\": \"sharpen\"}]}", NULL, NULL, NULL),
              FM_ERROR_INVALID_ARGUMENT, "unknown stage 'sharpen'");
  CHECK_ERROR(fm_run_pipeline(a, "{\"stages\": [{\"stage\": \"simplify\", \"ratio\": 1.5}]}", NULL,
                              NULL, NULL),
              FM_ERROR_INVALID_ARGUMENT, "ratio");
  CHECK_ERROR(fm_run_pipeline(a, "{\"stages\": [{\"stage\": \"denoise\", \"strenght\": 1}]}", NULL,
                              NULL, NULL),
              FM_ERROR_INVALID_ARGUMENT, "unknown option 'strenght'");
  g_scale_calls = 0;
  CHECK_ERROR(
      fm_run_pipeline(a,
                      "{\"stages\": [{\"stage\": \"test_scale\"}, {\"stage\": \"simplify\", "
                      "\"ratio\": 0}]}",
                      NULL, NULL, NULL),
      FM_ERROR_INVALID_ARGUMENT, "ratio");
  CHECK(g_scale_calls == 0); /* checked before the first stage ran */
  /* a stage error after an earlier stage ran: the mesh is unchanged */
  CHECK_ERROR(fm_run_pipeline(a,
                              "{\"stages\": [{\"stage\": \"simplify\", \"ratio\": 0.5}, "
                              "{\"stage\": \"test_scale\", \"fail\": true}]}",
                              NULL, NULL, NULL),
              FM_ERROR_INPUT, "asked to fail");
  CHECK(same_mesh(a, dense));
  CHECK_ERROR(fm_run_pipeline(a, NULL, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "pipeline_json");
  CHECK_ERROR(fm_run_pipeline(NULL, simplify_improve, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "mesh");
  CHECK(same_mesh(a, dense));

  /* fm_check_pipeline: the same verdicts, and fit without a target needs a
   * reference */
  CHECK_OK(fm_check_pipeline(simplify_improve, 0));
  CHECK_ERROR(fm_check_pipeline("{\"stages\": [{\"stage\": \"sharpen\"}]}", 0),
              FM_ERROR_INVALID_ARGUMENT, "fm_check_pipeline: ");
  CHECK_ERROR(fm_check_pipeline("{\"stages\": [{\"stage\": \"fit\"}]}", 0),
              FM_ERROR_INVALID_ARGUMENT, "needs a reference surface");
  CHECK_OK(fm_check_pipeline("{\"stages\": [{\"stage\": \"fit\"}]}", 1));
  CHECK_OK(fm_check_pipeline("{\"stages\": [{\"stage\": \"simplify\"}, {\"stage\": \"fit\"}]}", 0));
  CHECK_ERROR(fm_check_pipeline(NULL, 0), FM_ERROR_INVALID_ARGUMENT, "pipeline_json");

  fm_mesh_destroy(a);
  fm_mesh_destroy(b);
  fm_mesh_destroy(dense);
  trimesh_free(&t);
}

static void test_typed_subdivide(void) {
  trimesh t = icosphere(1); /* 42 vertices, 80 faces */
  fm_mesh* mesh = make_mesh(&t, NULL);
  fm_subdivide_options o;
  fm_mesh_info info;
  double* V;
  size_t nv, i;
  uint32_t* sizes;
  int quads = 1;

  fm_subdivide_options_default(&o);
  CHECK_OK(fm_subdivide(mesh, &o, NULL, NULL)); /* loop, 2 levels, limit */
  fm_mesh_info_default(&info);
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  CHECK(info.face_count == 80 * 16 && info.vertex_count == 642 && info.connectivity_changes == 1);
  V = mesh_positions(mesh, &nv);
  /* the loop limit surface of the inscribed polyhedron lies inside the sphere */
  for (i = 0; i < nv; ++i) {
    double r =
        sqrt(V[3 * i] * V[3 * i] + V[3 * i + 1] * V[3 * i + 1] + V[3 * i + 2] * V[3 * i + 2]);
    if (!(r > 0.85 && r < 1.0)) {
      CHECK(r > 0.85 && r < 1.0);
      break;
    }
  }
  free(V);
  fm_mesh_destroy(mesh);

  /* catmark, one level, quads kept: every triangle becomes 3 quads */
  mesh = make_mesh(&t, NULL);
  o.scheme = FM_SCHEME_CATMARK;
  o.levels = 1;
  o.triangulate = 0;
  o.mode = FM_SUBDIVIDE_INTERPOLATE;
  CHECK_OK(fm_subdivide(mesh, &o, NULL, NULL));
  CHECK_OK(fm_mesh_get_info(mesh, &info));
  CHECK(info.face_count == 3 * 80 && info.vertex_count == 42 + 120 + 80);
  sizes = (uint32_t*)malloc(info.face_count * sizeof(uint32_t));
  CHECK_OK(fm_mesh_get_faces(mesh, sizes, info.face_count, NULL, 0));
  for (i = 0; i < info.face_count; ++i) quads &= sizes[i] == 4;
  CHECK(quads);
  free(sizes);
  /* interpolate: the cage vertices are kept exactly (traced origins) */
  {
    int32_t* origin = (int32_t*)malloc(info.vertex_count * sizeof(int32_t));
    size_t traced = 0;
    CHECK_OK(fm_mesh_get_vertex_origin(mesh, origin, info.vertex_count));
    for (i = 0; i < info.vertex_count; ++i) traced += origin[i] >= 0;
    CHECK(traced == 42);
    free(origin);
  }
  o.levels = 9;
  CHECK_ERROR(fm_subdivide(mesh, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "levels");
  fm_mesh_destroy(mesh);
  trimesh_free(&t);
}

/* fm_fit: a shrunken, noisy icosahedral cage fitted to the unit sphere given
 * as a mesh and as a file; errors when the target is missing or doubled. */
static void test_typed_fit(void) {
  trimesh cage = icosphere(1), target = icosphere(3);
  double *shrunk = (double*)malloc(cage.nv * 3 * sizeof(double)), *V, *W;
  fm_mesh *mesh, *file_mesh, *goal = make_mesh(&target, NULL);
  fm_fit_options o;
  double before = 0, after = 0;
  size_t i, nv;
  char path[512];
  FILE* out;

  for (i = 0; i < cage.nv * 3; ++i) shrunk[i] = 0.7 * cage.V[i];
  mesh = make_mesh(&cage, shrunk);
  fm_fit_options_default(&o);
  o.levels = 2;
  CHECK_OK(fm_fit(mesh, goal, &o, NULL, NULL));
  CHECK_OK(fm_mesh_get_stage_metric(mesh, "rms_before", &before));
  CHECK_OK(fm_mesh_get_stage_metric(mesh, "rms_after", &after));
  printf("  fit: rms distance to the target %.5f -> %.5f\n", before, after);
  CHECK(before > 0.2 && after < 0.01);
  V = mesh_positions(mesh, &nv);
  CHECK(nv == cage.nv && mesh_faces(mesh) == cage.nf); /* the cage moved, same connectivity */
  CHECK(max_abs_diff(V, shrunk, nv * 3) > 0.2);

  /* the same target as an OBJ file */
  snprintf(path, sizeof path, "%s/fm_fit_target_%d.obj",
           getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp", (int)(uniform01() * 1e6));
  out = fopen(path, "w");
  CHECK(out != NULL);
  if (out) {
    for (i = 0; i < target.nv; ++i)
      fprintf(out, "v %.17g %.17g %.17g\n", target.V[3 * i], target.V[3 * i + 1],
              target.V[3 * i + 2]);
    for (i = 0; i < target.nf; ++i)
      fprintf(out, "f %u %u %u\n", target.F[3 * i] + 1, target.F[3 * i + 1] + 1,
              target.F[3 * i + 2] + 1);
    fclose(out);
    file_mesh = make_mesh(&cage, shrunk);
    o.target_file = path;
    CHECK_OK(fm_fit(file_mesh, NULL, &o, NULL, NULL));
    W = mesh_positions(file_mesh, NULL);
    CHECK(max_abs_diff(V, W, nv * 3) <= 1e-12);
    free(W);
    /* both, or neither: an error, nothing changes */
    CHECK_ERROR(fm_fit(file_mesh, goal, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "not both");
    remove(path);
    fm_mesh_destroy(file_mesh);
  }
  o.target_file = NULL;
  CHECK_ERROR(fm_fit(mesh, NULL, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "no target");
  /* a missing file is an input error naming it (a C++ exception, mapped) */
  o.target_file = "/nonexistent/fairmesh_target.obj";
  CHECK_ERROR(fm_fit(mesh, NULL, &o, NULL, NULL), FM_ERROR_INPUT, "fairmesh_target.obj");
  o.target_file = NULL;
  o.smoothness = 0.0; /* the range is (0, 1e6] */
  CHECK_ERROR(fm_fit(mesh, goal, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "smoothness");
  W = mesh_positions(mesh, NULL);
  CHECK(max_abs_diff(V, W, nv * 3) == 0.0);
  free(W);
  free(V);
  free(shrunk);
  fm_mesh_destroy(mesh);
  fm_mesh_destroy(goal);
  trimesh_free(&cage);
  trimesh_free(&target);
}

/* A caller with an older, smaller struct (only the first members): the rest
 * takes the defaults, whatever lies beyond its size. */
typedef struct {
  size_t size;
  double strength;
} denoise_options_v0; /* a hypothetical first version: strength only */

typedef struct {
  fm_denoise_options current;
  double appended; /* a member a newer header might add */
} denoise_options_next;

static void test_typed_versioning(void) {
  trimesh t = icosphere(2);
  double* noisy = radial_noise(t.V, t.nv, 0.03);
  fm_mesh *a = make_mesh(&t, noisy), *b = make_mesh(&t, noisy);
  fm_denoise_options o;
  denoise_options_v0 old;
  denoise_options_next next;
  double *Va, *Vb;
  unsigned char buffer[sizeof(fm_denoise_options)];
  size_t i, nv = t.nv, cut = offsetof(fm_denoise_options, lambda);
  int untouched = 1;

  /* init with an old size writes only those bytes */
  memset(buffer, 0xAB, sizeof buffer);
  CHECK_OK(fm_denoise_options_init((fm_denoise_options*)(void*)buffer, sizeof old));
  memcpy(&old, buffer, sizeof old);
  CHECK(old.size == sizeof old && old.strength == 0.7);
  for (i = sizeof old; i < sizeof buffer; ++i) untouched &= buffer[i] == 0xAB;
  CHECK(untouched);
  CHECK(sizeof old == cut); /* the layout this test relies on */

  /* an old caller: strength given, the rest are defaults even though the
   * bytes after its struct are garbage */
  memset(&o, 0x7F, sizeof o);
  memcpy(&o, buffer, sizeof old);
  o.strength = 0.25;
  o.boundary = 12345; /* beyond size: never read */
  CHECK_OK(fm_denoise(a, &o, NULL, NULL));
  CHECK_OK(fm_run_stage(b, "denoise", "strength=0.25", NULL, NULL));
  Va = mesh_positions(a, NULL);
  Vb = mesh_positions(b, NULL);
  CHECK(max_abs_diff(Va, Vb, nv * 3) == 0.0);
  CHECK(max_abs_diff(Va, noisy, nv * 3) > 1e-3);
  free(Va);

  /* a size in the middle of a member: that member takes its default */
  fm_mesh_destroy(a);
  a = make_mesh(&t, noisy);
  fm_denoise_options_default(&o);
  o.strength = 0.25;
  o.lambda = 5.0; /* cut off: lambda stays 0 (from strength) */
  o.size = cut + 4;
  CHECK_OK(fm_denoise(a, &o, NULL, NULL));
  Va = mesh_positions(a, NULL);
  CHECK(max_abs_diff(Va, Vb, nv * 3) == 0.0);
  free(Va);
  free(Vb);

  /* a newer caller: larger struct, accepted while the unknown bytes are 0 */
  memset(&next, 0, sizeof next);
  CHECK_OK(fm_denoise_options_init(&next.current, sizeof next));
  CHECK(next.current.size == sizeof next && next.appended == 0.0);
  CHECK_OK(fm_denoise(a, &next.current, NULL, NULL));
  next.appended = 1.5;
  CHECK_ERROR(fm_denoise(a, &next.current, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "does not know");

  /* uninitialised or impossible sizes */
  fm_denoise_options_default(&o);
  o.size = 0;
  CHECK_ERROR(fm_denoise(a, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "fm_denoise: options->size is 0 (initialise it with fm_denoise_options_default)");
  o.size = 4;
  CHECK_ERROR(fm_denoise(a, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "smaller than its size member");
  {
    fm_subdivide_options sd;
    fm_subdivide_options_default(&sd);
    sd.size = 0;
    CHECK_ERROR(fm_subdivide(a, &sd, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "size is 0");
  }
  fm_mesh_destroy(a);
  fm_mesh_destroy(b);
  free(noisy);
  trimesh_free(&t);
}

#ifdef HAVE_PTHREAD
typedef struct {
  fm_mesh* mesh;
  fm_status status;
  char message[256]; /* copied: the thread's message dies with the thread */
} typed_error_args;

static void* typed_error_worker(void* arg) {
  typed_error_args* a = (typed_error_args*)arg;
  fm_denoise_options o;
  fm_denoise_options_default(&o);
  o.strength = 2.0;
  a->status = fm_denoise(a->mesh, &o, NULL, NULL);
  strncpy(a->message, fm_last_error_message(), sizeof a->message - 1);
  a->message[sizeof a->message - 1] = '\0';
  return NULL;
}
#endif

/* Out-of-range values, unknown enumeration values, NaN, NULL handles: the
 * status, a message naming the member, the mesh unchanged; messages are per
 * thread. */
static void test_typed_errors(void) {
  trimesh t = icosphere(2);
  fm_mesh* mesh = make_mesh(&t, NULL);
  fm_denoise_options o;
  fm_improve_options im;
  double* V;

  fm_denoise_options_default(&o);
  o.strength = 1.5;
  CHECK_ERROR(fm_denoise(mesh, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "strength");
  fm_denoise_options_default(&o);
  o.boundary = 7;
  CHECK_ERROR(fm_denoise(mesh, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "fm_denoise: options->boundary is 7 (accepted: FM_DENOISE_BOUNDARY_FIXED = 0");
  o.boundary = -1;
  CHECK_ERROR(fm_denoise(mesh, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "boundary is -1");
  fm_denoise_options_default(&o);
  o.feature_angle = NAN;
  CHECK_ERROR(fm_denoise(mesh, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "options->feature_angle is NaN");
  fm_denoise_options_default(&o);
  o.normal_guided_iterations = 1000;
  CHECK_ERROR(fm_denoise(mesh, &o, NULL, NULL), FM_ERROR_INVALID_ARGUMENT,
              "normal_guided_iterations");
  fm_improve_options_default(&im);
  im.density = -0.5;
  CHECK_ERROR(fm_improve(mesh, NULL, &im, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "density");
  CHECK_ERROR(fm_denoise(NULL, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "mesh is NULL");
  CHECK_ERROR(fm_fit(NULL, mesh, NULL, NULL, NULL), FM_ERROR_INVALID_ARGUMENT, "mesh is NULL");
  V = mesh_positions(mesh, NULL);
  CHECK(max_abs_diff(V, t.V, t.nv * 3) == 0.0);
  free(V);
  CHECK_OK(fm_denoise(mesh, NULL, NULL, NULL)); /* clears the message */
  CHECK(fm_last_error_message()[0] == '\0');
#ifdef HAVE_PTHREAD
  {
    pthread_t thread;
    typed_error_args args;
    memset(&args, 0, sizeof args);
    args.mesh = make_mesh(&t, NULL);
    CHECK(pthread_create(&thread, NULL, typed_error_worker, &args) == 0);
    CHECK(pthread_join(thread, NULL) == 0);
    CHECK(args.status == FM_ERROR_INVALID_ARGUMENT && strstr(args.message, "strength") != NULL);
    CHECK(fm_last_error_message()[0] == '\0'); /* this thread's message is still empty */
    fm_mesh_destroy(args.mesh);
  }
#endif
  fm_mesh_destroy(mesh);
  trimesh_free(&t);
}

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
    {"stage_registry", test_stage_registry},
    {"run_stage", test_run_stage},
    {"run_stage_connectivity", test_run_stage_connectivity},
    {"typed_defaults", test_typed_defaults},
    {"typed_versioning", test_typed_versioning},
    {"typed_errors", test_typed_errors},
    {"typed_denoise", test_typed_denoise},
    {"typed_simplify_improve", test_typed_simplify_improve},
    {"typed_subdivide", test_typed_subdivide},
    {"typed_fit", test_typed_fit},
    {"run_pipeline", test_run_pipeline},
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
