// Normals rebuilt per smoothing group of the input normals (scene/vertex_normals.hpp), the one
// rebuild that denoise and fit share: area-weighted, smooth across welded copies with equal
// input normals, hard where the input normals differ, a polygon's Newell normal at all of its
// corners.

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "fixtures.hpp"
#include "scene/vertex_normals.hpp"
#include "scene_fixtures.hpp"

using namespace fairmesh;

namespace {

Eigen::Vector3d at(const AttributeStream& s, std::size_t v) {
  return {s.at(v, 0), s.at(v, 1), s.at(v, 2)};
}

// The icosphere as a primitive with radial NORMALs whose first `copies` vertices are
// duplicated (a UV seam: same position, same normal) by faces that use the copies instead.
struct SeamedSphere {
  Mesh mesh;
  std::vector<std::int64_t> id;  // welded vertex of each primitive vertex
  fixtures::VF vf;
};

SeamedSphere seamed_sphere(int copies) {
  SeamedSphere s;
  s.vf = fixtures::icosphere(2);
  s.mesh = fixtures::mesh(s.vf);
  Primitive& p = s.mesh.primitives[0];
  AttributeStream nrm{.name = "NORMAL", .components = 3};
  AttributeStream& pos = *p.find("POSITION");
  const auto nv = static_cast<std::size_t>(s.vf.V.rows());
  for (std::size_t v = 0; v < nv; ++v) s.id.push_back(static_cast<std::int64_t>(v));
  for (int c = 0; c < copies; ++c) {
    for (int k = 0; k < 3; ++k) pos.values.push_back(s.vf.V(c, k));
    s.id.push_back(c);
  }
  for (std::size_t v = 0; v < pos.count(); ++v) {
    const Eigen::Vector3d n = at(pos, v).normalized();
    nrm.values.insert(nrm.values.end(), {n.x(), n.y(), n.z()});
  }
  p.attributes.push_back(nrm);
  // every second face through a copied vertex uses the copy
  std::vector<int> uses(static_cast<std::size_t>(copies), 0);
  for (std::size_t c = 0; c < p.indices.size(); ++c) {
    const std::uint32_t v = p.indices[c];
    if (v < static_cast<std::uint32_t>(copies) && uses[v]++ % 2 == 1)
      p.indices[c] = static_cast<std::uint32_t>(nv) + v;
  }
  return s;
}

detail::VertexId ids(const std::vector<std::int64_t>& id) {
  return [&id](std::size_t, std::size_t v) { return v < id.size() ? id[v] : -1; };
}

}  // namespace

TEST_CASE("normals per group: smooth across welded copies, area-weighted from the new positions") {
  SeamedSphere s = seamed_sphere(5);
  // stretch along z: the normals must follow the new shape
  AttributeStream& pos = *s.mesh.primitives[0].find("POSITION");
  for (std::size_t v = 0; v < pos.count(); ++v) pos.values[3 * v + 2] *= 2.0;
  const detail::NormalGroups groups = detail::normal_groups(s.mesh, ids(s.id));
  CHECK(groups.count == static_cast<std::size_t>(s.vf.V.rows()));  // copies join their vertex
  CHECK(detail::rebuild_normals_per_group(s.mesh, groups) == 0);   // no morph targets

  const AttributeStream& nrm = *s.mesh.primitives[0].find("NORMAL");
  const auto nv = static_cast<std::size_t>(s.vf.V.rows());
  for (std::size_t c = 0; c < 5; ++c) CHECK((at(nrm, c) - at(nrm, nv + c)).norm() < 1e-15);
  // the area-weighted normal of vertex 0 from the stretched triangles, computed here
  Eigen::Vector3d expected = Eigen::Vector3d::Zero();
  for (Eigen::Index f = 0; f < s.vf.F.rows(); ++f) {
    Eigen::Vector3d p[3];
    bool has0 = false;
    for (int k = 0; k < 3; ++k) {
      p[k] = s.vf.V.row(s.vf.F(f, k)).transpose();
      p[k].z() *= 2.0;
      has0 = has0 || s.vf.F(f, k) == 0;
    }
    if (has0) expected += (p[1] - p[0]).cross(p[2] - p[0]);
  }
  CHECK((at(nrm, 0) - expected.normalized()).norm() < 1e-12);
  // every normal is a unit vector pointing outward
  for (std::size_t v = 0; v < nrm.count(); ++v) {
    CHECK(at(nrm, v).norm() == doctest::Approx(1.0).epsilon(1e-12));
    CHECK(at(nrm, v).dot(at(pos, v)) > 0.0);
  }
}

TEST_CASE("normals per group: the input's hard edges stay hard, tangents turn with the normal") {
  Mesh cube = fixtures::seamed_cube();  // 6 sides of 4 vertices, flat normals per side
  Primitive& p = cube.primitives[0];
  // a TANGENT per vertex, perpendicular to its normal, handedness -1
  AttributeStream tan{.name = "TANGENT", .components = 4};
  const AttributeStream& n0 = *p.find("NORMAL");
  for (std::size_t v = 0; v < n0.count(); ++v) {
    const Eigen::Vector3d t = at(n0, v).unitOrthogonal();
    tan.values.insert(tan.values.end(), {t.x(), t.y(), t.z(), -1.0});
  }
  p.attributes.push_back(tan);
  // welded ids: equal positions share an id (8 corners)
  const AttributeStream& pos = *p.find("POSITION");
  std::vector<std::int64_t> id(pos.count());
  for (std::size_t v = 0; v < pos.count(); ++v)
    id[v] = static_cast<std::int64_t>(std::lround(pos.at(v, 0)) * 4 +
                                      std::lround(pos.at(v, 1)) * 2 + std::lround(pos.at(v, 2)));
  const detail::NormalGroups groups = detail::normal_groups(cube, ids(id));
  CHECK(groups.count == 24);  // 8 corners x 3 sides: the normals differ, no group joins
  // shear z += x / 2: every side stays planar; the z sides tilt to (-1/2, 0, 1), the others
  // keep their axis normals
  AttributeStream& P = *p.find("POSITION");
  for (std::size_t v = 0; v < P.count(); ++v) P.values[3 * v + 2] += 0.5 * P.at(v, 0);
  detail::rebuild_normals_per_group(cube, groups);
  const AttributeStream& n = *p.find("NORMAL");
  const AttributeStream& t = *p.find("TANGENT");
  const Eigen::Vector3d top = Eigen::Vector3d(-0.5, 0.0, 1.0).normalized();
  for (std::size_t v = 0; v < n.count(); ++v) {
    // each side is planar after the shear: all 4 of its vertices share the side's normal
    const std::size_t side = v / 4;
    CHECK((at(n, v) - at(n, 4 * side)).norm() < 1e-12);
    CHECK(std::abs(at(n, v).dot(at(t, v).head<3>())) < 1e-12);  // re-orthogonalised
    CHECK(at(t, v).head<3>().norm() == doctest::Approx(1.0));
    CHECK(t.at(v, 3) == -1.0);  // handedness kept
  }
  // the +z side (axis 2, side 1: vertices 20..23) has the sheared plane's normal
  CHECK((at(n, 20) - top).norm() < 1e-12);
  // corners of different sides keep different normals (hard edges)
  CHECK((at(n, 20) - at(n, 4)).norm() > 0.5);
}

TEST_CASE("normals per group: a polygon gives its Newell normal to all of its corners") {
  Mesh m;
  Primitive p;
  AttributeStream pos{.name = "POSITION", .components = 3};
  AttributeStream nrm{.name = "NORMAL", .components = 3};
  // a non-planar quad: corner 2 lifted
  pos.values = {0, 0, 0, 1, 0, 0, 1, 1, 0.4, 0, 1, 0};
  nrm.values = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  p.attributes = {pos, nrm};
  p.indices = {0, 1, 2, 3};
  p.face_sizes = {4};
  m.primitives.push_back(p);
  const std::vector<std::int64_t> id = {0, 1, 2, 3};
  detail::rebuild_normals_per_group(m, detail::normal_groups(m, ids(id)));
  const AttributeStream& n = *m.primitives[0].find("NORMAL");
  // Newell: sum over edges of p_k x p_k+1
  Eigen::Vector3d newell = Eigen::Vector3d::Zero();
  for (int k = 0; k < 4; ++k)
    newell +=
        at(pos, static_cast<std::size_t>(k)).cross(at(pos, static_cast<std::size_t>((k + 1) % 4)));
  for (std::size_t v = 0; v < 4; ++v) CHECK((at(n, v) - newell.normalized()).norm() < 1e-12);
  // a fan would give corner 1 only the first triangle's normal: not what we get
  const Eigen::Vector3d fan1 =
      (at(pos, 1) - at(pos, 0)).cross(at(pos, 2) - at(pos, 0)).normalized();
  CHECK((at(n, 1) - fan1).norm() > 1e-3);
}
