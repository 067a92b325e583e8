#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>

#include "fairmesh/core/error.hpp"
#include "fairmesh/core/random.hpp"
#include "fairmesh/eval/noise.hpp"
#include "fairmesh/geometry/metrics.hpp"
#include "fixtures.hpp"

using namespace fairmesh;

TEST_CASE("Random: xoshiro256** seeded by splitmix64 matches an independent implementation") {
  // Reference values from a straight Python transcription of the published
  // splitmix64 / xoshiro256** algorithms with fairmesh's (seed, stream) mixing.
  Random r(42);
  CHECK(r.next() == 0xb41e7a2844af093aull);
  CHECK(r.next() == 0x6c511d2ca502a669ull);
  CHECK(r.next() == 0x95f2c8633d239000ull);
  CHECK(r.next() == 0x28f5523366e81808ull);
  Random s(42, 3);
  CHECK(s.next() == 0x900116e3f714a6c6ull);
  CHECK(s.next() == 0x92823fb2a5f2b205ull);
  // Polar-method deviates (Python used math.log; fairmesh its own logarithm).
  Random n(7);
  const double expected[6] = {-0.33899797300616696, -1.4369668838922325, -0.5592239565306911,
                              -1.0944588085116238,  -0.3651865137464464, 0.17310823290317132};
  for (const double e : expected) CHECK(n.normal() == doctest::Approx(e).epsilon(1e-15));
}

TEST_CASE("Random: uniform, below, normal statistics") {
  Random r(1);
  double sum = 0, sum2 = 0, lo = 1, hi = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    lo = std::min(lo, u);
    hi = std::max(hi, u);
    sum += u;
  }
  CHECK(lo >= 0.0);
  CHECK(hi < 1.0);
  CHECK(sum / n == doctest::Approx(0.5).epsilon(0.01));
  int counts[7] = {};
  for (int i = 0; i < 70000; ++i) ++counts[r.below(7)];
  for (const int c : counts) CHECK(c == doctest::Approx(10000).epsilon(0.05));
  sum = 0;
  double sum4 = 0;
  for (int i = 0; i < n; ++i) {
    const double g = r.normal();
    sum += g;
    sum2 += g * g;
    sum4 += g * g * g * g;
  }
  CHECK(std::abs(sum / n) < 0.01);
  CHECK(sum2 / n == doctest::Approx(1.0).epsilon(0.01));
  CHECK(sum4 / n == doctest::Approx(3.0).epsilon(0.05));  // Gaussian kurtosis
}

TEST_CASE("reproducible_log agrees with std::log") {
  Random r(3);
  for (int i = 0; i < 10000; ++i) {
    const double x = std::ldexp(r.uniform() + 0.5, static_cast<int>(r.below(200)) - 100);
    CHECK(std::abs(reproducible_log(x) - std::log(x)) <=
          4e-16 * std::max(1.0, std::abs(std::log(x))));
  }
  CHECK(reproducible_log(1.0) == 0.0);
  CHECK(std::isinf(reproducible_log(0.0)));
  CHECK(std::isnan(reproducible_log(-1.0)));
}

TEST_CASE("noise: same seed same output, different seeds differ") {
  const TriMesh clean = fixtures::icosphere(3).mesh();
  TriMesh a = clean, b = clean, c = clean;
  add_noise(a, {.sigma = 0.2, .seed = 5});
  add_noise(b, {.sigma = 0.2, .seed = 5});
  add_noise(c, {.sigma = 0.2, .seed = 6});
  bool ab = true, ac = true;
  for (const auto vh : a.vertices()) {
    ab = ab && a.point(vh) == b.point(vh);
    ac = ac && a.point(vh) == c.point(vh);
  }
  CHECK(ab);
  CHECK_FALSE(ac);
  // another stream is another sequence
  TriMesh d = clean;
  add_noise(d, {.sigma = 0.2, .seed = 5, .stream = 1});
  CHECK(d.point(d.vertex_handle(0)) != a.point(a.vertex_handle(0)));
}

TEST_CASE("noise: measured sigma matches") {
  const TriMesh clean = fixtures::icosphere(5).mesh();  // 10242 vertices
  const double h = mean_edge_length(clean);

  SUBCASE("normal mode, relative sigma") {
    TriMesh m = clean;
    const auto r = add_noise(m, {.sigma = 0.3, .mode = NoiseMode::normal, .seed = 11});
    CHECK(r.sigma == doctest::Approx(0.3 * h));
    CHECK(r.mean_edge_length == doctest::Approx(h));
    CHECK(r.displaced == clean.n_vertices());
    // the area-weighted vertex normals, computed independently
    std::vector<TriMesh::Point> normals(clean.n_vertices(), TriMesh::Point(0, 0, 0));
    for (const auto fh : clean.faces()) {
      const auto n = clean.calc_face_normal(fh) * clean.calc_face_area(fh);
      for (const auto vh : clean.fv_range(fh)) normals[static_cast<std::size_t>(vh.idx())] += n;
    }
    double sum = 0, sum2 = 0, tangential = 0;
    for (const auto vh : m.vertices()) {
      const auto n = normals[static_cast<std::size_t>(vh.idx())].normalized();
      const auto d = m.point(vh) - clean.point(vh);
      const double along = d | n;
      sum += along;
      sum2 += along * along;
      tangential = std::max(tangential, (d - along * n).norm());
    }
    const double n = static_cast<double>(m.n_vertices());
    CHECK(std::sqrt(sum2 / n) == doctest::Approx(r.sigma).epsilon(0.03));
    CHECK(std::abs(sum / n) < 0.05 * r.sigma);
    CHECK(tangential < 1e-12);  // purely along the normal
    CHECK(r.rms_displacement == doctest::Approx(std::sqrt(sum2 / n)));
  }
  SUBCASE("isotropic mode, absolute sigma") {
    TriMesh m = clean;
    const auto r = add_noise(
        m,
        {.sigma = 0.004, .scale = NoiseScale::absolute, .mode = NoiseMode::isotropic, .seed = 12});
    CHECK(r.sigma == 0.004);
    double s2[3] = {0, 0, 0};
    for (const auto vh : m.vertices()) {
      const auto d = m.point(vh) - clean.point(vh);
      for (int k = 0; k < 3; ++k) s2[k] += d[k] * d[k];
    }
    const double n = static_cast<double>(m.n_vertices());
    for (const double s : s2) CHECK(std::sqrt(s / n) == doctest::Approx(0.004).epsilon(0.03));
    CHECK(r.rms_displacement == doctest::Approx(0.004 * std::sqrt(3.0)).epsilon(0.03));
  }
}

TEST_CASE("noise: boundary handling and bad options") {
  const TriMesh g = fixtures::grid(10, 10).mesh();
  TriMesh m = g;
  const auto r = add_noise(m, {.sigma = 0.5, .seed = 2, .displace_boundary = false});
  CHECK(r.skipped == 40);
  CHECK(r.displaced == 81);
  for (const auto vh : m.vertices()) {
    if (g.is_boundary(vh)) CHECK(m.point(vh) == g.point(vh));
    // normal noise on a plane moves only z
    CHECK(m.point(vh)[0] == g.point(vh)[0]);
  }
  // a skipped vertex does not shift the others' noise
  TriMesh all = g;
  add_noise(all, {.sigma = 0.5, .seed = 2});
  const auto center = m.vertex_handle(60);
  CHECK(all.point(center) == m.point(center));
  CHECK_THROWS_AS(add_noise(m, {.sigma = -1.0}), InvalidArgument);
  CHECK_THROWS_AS(add_noise(m, {.sigma = NAN}), InvalidArgument);
  TriMesh zero = g;
  add_noise(zero, {.sigma = 0.0});
  CHECK(zero.point(center) == g.point(center));
}
