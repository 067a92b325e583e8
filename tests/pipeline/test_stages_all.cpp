// Properties every built-in stage must have, checked for each registered stage
// with its default options: a mesh split into two primitives (each with its own
// copy of the shared border vertices and a UV stream) stays crack-free, closed
// and finite; the stage is deterministic; the input scene of a failing
// pipeline is left unchanged.

#include <doctest/doctest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "fairmesh/core/error.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/scene/topology.hpp"
#include "fairmesh/scene/weld.hpp"
#include "fixtures.hpp"

using namespace fairmesh;
namespace fs = std::filesystem;

namespace {

// A noisy icosphere whose faces are split into two primitives by the sign of
// the face centroid's x coordinate.
Mesh split_sphere(int level, double noise) {
  const fixtures::VF s = fixtures::icosphere(level);
  const Positions V = fixtures::noisy(s.V, noise, 3);
  Mesh mesh;
  mesh.name = "split sphere";
  for (int side = 0; side < 2; ++side) {
    Primitive p;
    AttributeStream pos{.name = "POSITION", .components = 3};
    AttributeStream uv{.name = "TEXCOORD_0", .components = 2};
    std::map<int, std::uint32_t> local;
    for (Eigen::Index f = 0; f < s.F.rows(); ++f) {
      const double cx = s.V(s.F(f, 0), 0) + s.V(s.F(f, 1), 0) + s.V(s.F(f, 2), 0);
      if ((cx < 0) != (side == 0)) continue;
      for (int k = 0; k < 3; ++k) {
        const int v = s.F(f, k);
        auto [it, added] = local.emplace(v, static_cast<std::uint32_t>(local.size()));
        if (added) {
          for (int c = 0; c < 3; ++c) pos.values.push_back(V(v, c));
          uv.values.push_back(0.5 + 0.5 * s.V(v, 1));
          uv.values.push_back(0.5 + 0.5 * s.V(v, 2));
        }
        p.indices.push_back(it->second);
      }
    }
    p.attributes = {pos, uv};
    p.source_primitive = side;
    mesh.primitives.push_back(std::move(p));
  }
  return mesh;
}

// Options that make a stage runnable on its own: fit needs a target surface.
StageOptions runnable_options(const StageInfo& info) {
  StageOptions given;
  for (const auto& o : info.options)
    if (o.name == "target") {
      const fs::path target = fs::path(FAIRMESH_TEST_TMP_DIR) /
                              ("stages_all_target_" + std::to_string(::getpid()) + ".obj");
      fs::create_directories(target.parent_path());
      const fixtures::VF s = fixtures::icosphere(4);
      std::ofstream out(target);
      out.precision(17);
      for (Eigen::Index v = 0; v < s.V.rows(); ++v)
        out << "v " << s.V(v, 0) << ' ' << s.V(v, 1) << ' ' << s.V(v, 2) << '\n';
      for (Eigen::Index f = 0; f < s.F.rows(); ++f)
        out << "f " << s.F(f, 0) + 1 << ' ' << s.F(f, 1) + 1 << ' ' << s.F(f, 2) + 1 << '\n';
      given["target"] = target.string();
    }
  return given;
}

}  // namespace

TEST_CASE("every stage: a two-primitive mesh stays crack-free, closed, finite and deterministic") {
  const StageRegistry registry = StageRegistry::builtin();
  REQUIRE(registry.stages().size() >= 5);
  int checked = 0;
  for (const StageInfo& info : registry.stages()) {
    CAPTURE(info.name);
    Scene scene;
    scene.meshes.push_back(split_sphere(3, 0.01));
    PipelineSpec spec;
    spec.steps.push_back({info.name, registry.validate(info.name, runnable_options(info))});
    Scene again = scene;
    run_pipeline(scene, spec, registry, {.threads = 1});
    run_pipeline(again, spec, registry, {.threads = 2});
    const Mesh& out = scene.meshes[0];
    REQUIRE(out.primitives.size() >= 1);
    for (std::size_t p = 0; p < out.primitives.size(); ++p) {
      const auto* pos = out.primitives[p].find("POSITION");
      REQUIRE(pos != nullptr);
      CHECK(std::all_of(pos->values.begin(), pos->values.end(),
                        [](double x) { return std::isfinite(x); }));
      CHECK(out.primitives[p].find("TEXCOORD_0") != nullptr);  // UVs carried
      CHECK(pos->values == again.meshes[0].primitives[p].find("POSITION")->values);
    }
    // Welding the output by exact position gives one closed surface: the
    // border shared by the two primitives did not open.
    const TopologyReport topo = analyze_topology(weld(out));
    CHECK(topo.boundary_edges == 0);
    CHECK(topo.nonmanifold_edges == 0);
    CHECK(topo.components.size() == 1);
    ++checked;
  }
  CHECK(checked == static_cast<int>(registry.stages().size()));
}

TEST_CASE("every stage: a failing pipeline leaves the scene unchanged") {
  const StageRegistry registry = StageRegistry::builtin();
  Scene scene;
  scene.meshes.push_back(split_sphere(2, 0.01));
  // the second mesh has a NaN position: every stage must refuse it
  Mesh bad = split_sphere(2, 0.01);
  bad.primitives[0].find("POSITION")->values[4] = std::nan("");
  scene.meshes.push_back(bad);
  for (const StageInfo& info : registry.stages()) {
    CAPTURE(info.name);
    Scene copy = scene;
    PipelineSpec spec;
    spec.steps.push_back({info.name, registry.validate(info.name, runnable_options(info))});
    CHECK_THROWS_AS(run_pipeline(copy, spec, registry, {.threads = 2}), Error);
    CHECK(copy.meshes[0].primitives[0].find("POSITION")->values ==
          scene.meshes[0].primitives[0].find("POSITION")->values);
  }
}
