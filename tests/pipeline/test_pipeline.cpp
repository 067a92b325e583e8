#include <doctest/doctest.h>

#include <atomic>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>

#include "fairmesh/core/error.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "pipeline/run_steps.hpp"

using namespace fairmesh;

namespace {

Mesh triangle_mesh(const std::string& name, double offset) {
  Mesh m;
  m.name = name;
  Primitive p;
  AttributeStream pos{.name = "POSITION", .components = 3};
  pos.values = {offset, 0, 0, offset + 1, 0, 0, offset, 1, 0, offset + 1, 1, 0};
  p.attributes.push_back(pos);
  p.indices = {0, 1, 2, 1, 3, 2};
  m.primitives.push_back(p);
  return m;
}

Scene scene_of(int meshes) {
  Scene s;
  for (int i = 0; i < meshes; ++i)
    s.meshes.push_back(triangle_mesh("m" + std::to_string(i), 10.0 * i));
  return s;
}

// Test stages: affine maps of POSITION, a failing stage and a connectivity change.
class Affine : public Stage {
 public:
  Affine(std::string name, double scale, double shift, std::atomic<int>* calls)
      : name_(std::move(name)), scale_(scale), shift_(shift), calls_(calls) {}
  std::string name() const override { return name_; }
  StageReport run(Mesh& mesh, const StageContext& ctx) const override {
    if (calls_) ++*calls_;
    for (auto& p : mesh.primitives)
      for (double& v : p.find("POSITION")->values) v = v * scale_ + shift_;
    ctx.progress->report("work", 0.5);
    StageReport r;
    r.metric("scale", scale_);
    r.note("kind", "affine");
    return r;
  }

 private:
  std::string name_;
  double scale_, shift_;
  std::atomic<int>* calls_;
};

// Reports two phases that each run from 0 to 1, as the real stages do (the
// library's first phase carries the stage name, as denoise's "denoise: topology").
class Phases : public Stage {
 public:
  std::string name() const override { return "phases"; }
  StageReport run(Mesh&, const StageContext& ctx) const override {
    for (const char* phase : {"phases: first", "second", "phases"})
      for (double f : {0.0, 0.3, 0.7, 1.0}) ctx.progress->report(phase, f);
    return {};
  }
};

// A setup phase and a first solve, then four steps "round k/4" (0, 0.5, 1 each) with a repeated
// solver phase between them, as improve's repair rounds report.
class Steps : public Stage {
 public:
  std::string name() const override { return "steps"; }
  StageReport run(Mesh&, const StageContext& ctx) const override {
    ctx.progress->report("setup", 1.0);
    ctx.progress->report("factorization", 1.0);  // the first solve
    for (int k = 1; k <= 4; ++k) {
      for (double f : {0.0, 0.5, 1.0}) ctx.progress->report("round " + std::to_string(k) + "/4", f);
      ctx.progress->report("factorization", 1.0);
    }
    return {};
  }
};

class Fail : public Stage {
 public:
  std::string name() const override { return "fail"; }
  StageReport run(Mesh& mesh, const StageContext&) const override {
    if (mesh.name == "m1") throw ProcessingError("this mesh is cursed");
    return {};
  }
};

class DropFace : public Stage {
 public:
  std::string name() const override { return "drop_face"; }
  bool changes_connectivity() const override { return true; }
  StageReport run(Mesh& mesh, const StageContext&) const override {
    mesh.primitives[0].indices.resize(3);
    return {};
  }
};

class CheckReference : public Stage {
 public:
  std::string name() const override { return "check_reference"; }
  StageReport run(Mesh&, const StageContext& ctx) const override {
    StageReport r;
    r.metric("reference_faces",
             ctx.reference ? static_cast<double>(ctx.reference->primitives[0].face_count()) : -1.0);
    return r;
  }
};

std::atomic<int> g_calls{0};

StageRegistry test_registry() {
  StageRegistry reg;
  reg.add({"scale",
           "multiply positions",
           {{.name = "factor",
             .type = OptionType::number,
             .help = "scale factor",
             .default_value = 2.0,
             .min = 0.0,
             .max = 100.0,
             .min_exclusive = true},
            {.name = "mode",
             .type = OptionType::choice,
             .help = "",
             .default_value = std::string("uniform"),
             .choices = {"uniform", "other"}},
            {.name = "count",
             .type = OptionType::integer,
             .help = "",
             .default_value = 1LL,
             .min = 1,
             .max = 10},
            {.name = "flag", .type = OptionType::boolean, .help = "", .default_value = false}},
           [](const StageOptions& o) {
             return std::make_unique<Affine>("scale", option_number(o, "factor"), 0.0, &g_calls);
           }});
  reg.add({"shift",
           "add to positions",
           {{.name = "by", .type = OptionType::number, .default_value = 1.0}},
           [](const StageOptions& o) {
             return std::make_unique<Affine>("shift", 1.0, option_number(o, "by"), nullptr);
           }});
  reg.add({"fail", "fails on mesh m1", {}, [](const StageOptions&) {
             return std::make_unique<Fail>();
           }});
  reg.add({"drop_face", "", {}, [](const StageOptions&) { return std::make_unique<DropFace>(); }});
  reg.add({"phases", "", {}, [](const StageOptions&) { return std::make_unique<Phases>(); }});
  reg.add({"steps", "", {}, [](const StageOptions&) { return std::make_unique<Steps>(); }});
  reg.add({"check_reference", "", {}, [](const StageOptions&) {
             return std::make_unique<CheckReference>();
           }});
  return reg;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST_CASE("pipeline files are validated before any work, with errors listing what is accepted") {
  const auto reg = test_registry();
  auto parse = [&](const std::string& j) {
    return error_of([&] { parse_pipeline(j, reg, "p.json"); });
  };
  CHECK(parse("{").find("p.json: invalid JSON") == 0);
  CHECK(parse("[]").find("must be a JSON object") != std::string::npos);
  CHECK(parse(R"({"stages": []})").find("is empty") != std::string::npos);
  CHECK(parse(R"({"stagez": []})").find("unknown key \"stagez\" (accepted: stages, name") !=
        std::string::npos);
  CHECK(parse(R"({"stages": [{"stage": "nope"}]})")
            .find("stage 1: unknown stage 'nope' (accepted: scale, shift, fail") !=
        std::string::npos);
  CHECK(parse(R"({"stages": [{"stage": "scale", "factr": 2}]})")
            .find("scale: unknown option 'factr' (accepted: factor, mode, count, flag)") !=
        std::string::npos);
  CHECK(parse(R"({"stages": [{"stage": "scale", "factor": "big"}]})")
            .find("option 'factor' must be a number (got \"big\")") != std::string::npos);
  CHECK(
      parse(R"({"stages": [{"stage": "scale", "factor": 0}]})").find("must be (0, 100] (got 0)") !=
      std::string::npos);
  CHECK(parse(R"({"stages": [{"stage": "scale", "count": 2.5}]})").find("must be an integer") !=
        std::string::npos);
  CHECK(
      parse(R"({"stages": [{"stage": "scale", "count": 11}]})").find("must be [1, 10] (got 11)") !=
      std::string::npos);
  CHECK(parse(R"({"stages": [{"stage": "scale", "mode": "x"}]})")
            .find("must be one of uniform, other") != std::string::npos);
  CHECK(parse(R"({"stages": [{"stage": "scale", "flag": 1}]})").find("must be a boolean") !=
        std::string::npos);
  CHECK(parse(R"({"stages": [{"stage": "scale", "factor": [1]}]})")
            .find("must be a boolean, number or string") != std::string::npos);
  CHECK(parse(R"({"stages": [{"factor": 1}]})").find("needs a \"stage\" name") !=
        std::string::npos);

  const PipelineSpec ok = parse_pipeline(
      R"({"name": "t", "stages": [{"stage": "scale", "factor": 3}, {"stage": "shift"}]})", reg,
      "p.json");
  REQUIRE(ok.steps.size() == 2);
  CHECK(option_number(ok.steps[0].options, "factor") == 3.0);
  CHECK(option_integer(ok.steps[0].options, "count") == 1);  // default filled in
  CHECK(option_number(ok.steps[1].options, "by") == 1.0);
  // round trip through to_json
  const PipelineSpec again = parse_pipeline(to_json(ok), reg, "dump");
  CHECK(again.steps.size() == 2);
  CHECK(option_string(again.steps[0].options, "mode") == "uniform");
}

TEST_CASE("inline steps parse NAME:opt=value,opt=value with the same validation") {
  const auto reg = test_registry();
  const PipelineStep s = parse_step("scale:factor=0.5,mode=other,count=3,flag=yes", reg);
  CHECK(option_number(s.options, "factor") == 0.5);
  CHECK(option_string(s.options, "mode") == "other");
  CHECK(option_integer(s.options, "count") == 3);
  CHECK(option_bool(s.options, "flag"));
  CHECK(error_of([&] { parse_step("scale:factor", reg); }).find("expected option=value") !=
        std::string::npos);
  CHECK(error_of([&] { parse_step("scale:count=x", reg); }).find("must be an integer") !=
        std::string::npos);
  CHECK(error_of([&] { parse_step("bogus", reg); }).find("unknown stage 'bogus'") !=
        std::string::npos);
}

TEST_CASE("stages run in order on every mesh, once per mesh, with reports") {
  const auto reg = test_registry();
  Scene a = scene_of(5), b = scene_of(5);
  g_calls = 0;
  const auto spec_ab = parse_pipeline(
      R"({"stages": [{"stage": "scale", "factor": 2}, {"stage": "shift", "by": 1}]})", reg, "x");
  const auto spec_ba = parse_pipeline(
      R"({"stages": [{"stage": "shift", "by": 1}, {"stage": "scale", "factor": 2}]})", reg, "x");
  const PipelineReport ra = run_pipeline(a, spec_ab, reg);
  run_pipeline(b, spec_ba, reg);
  CHECK(g_calls == 10);
  CHECK(a.meshes[0].primitives[0].find("POSITION")->values[3] == 3.0);  // 1*2+1
  CHECK(b.meshes[0].primitives[0].find("POSITION")->values[3] == 4.0);  // (1+1)*2
  REQUIRE(ra.meshes.size() == 5);
  CHECK(ra.meshes[2].processed);
  REQUIRE(ra.meshes[2].stages.size() == 2);
  CHECK(ra.meshes[2].stages[0].stage == "scale");
  CHECK(ra.meshes[2].stages[0].metrics[0].second == 2.0);
  const auto j = nlohmann::json::parse(ra.to_json());
  CHECK(j["meshes"][1]["stages"][0]["metrics"]["scale"] == 2.0);
  CHECK(j["meshes"][1]["stages"][0]["notes"]["kind"] == "affine");
  CHECK(j["meshes"][1]["name"] == "m1");
}

TEST_CASE("results are identical for 1 and several threads; filters select meshes") {
  const auto reg = test_registry();
  const auto spec = parse_pipeline(
      R"({"stages": [{"stage": "scale", "factor": 1.7}, {"stage": "shift", "by": 0.3}]})", reg,
      "x");
  Scene one = scene_of(9), many = scene_of(9);
  run_pipeline(one, spec, reg, {.threads = 1});
  const auto rep = run_pipeline(many, spec, reg, {.threads = 4});
  CHECK(rep.threads == 4);
  for (int m = 0; m < 9; ++m)
    CHECK(one.meshes[m].primitives[0].find("POSITION")->values ==
          many.meshes[m].primitives[0].find("POSITION")->values);
  Scene some = scene_of(4);
  const auto r = run_pipeline(some, spec, reg, {.meshes = {"m2", "0"}});
  CHECK(r.meshes[0].processed);
  CHECK(!r.meshes[1].processed);
  CHECK(r.meshes[2].processed);
  CHECK(some.meshes[1].primitives[0].find("POSITION")->values ==
        scene_of(4).meshes[1].primitives[0].find("POSITION")->values);
  CHECK(error_of([&] {
          run_pipeline(some, spec, reg, {.meshes = {"nope"}});
        }).find("mesh selection 'nope'") != std::string::npos);
}

TEST_CASE("a failing stage names mesh and stage and leaves the scene unchanged") {
  const auto reg = test_registry();
  const auto spec =
      parse_pipeline(R"({"stages": [{"stage": "scale"}, {"stage": "fail"}]})", reg, "x");
  Scene s = scene_of(3);
  const Scene before = s;
  try {
    run_pipeline(s, spec, reg, {.threads = 2});
    FAIL("expected ProcessingError");
  } catch (const ProcessingError& e) {
    CHECK(std::string(e.what()) == "mesh 1 'm1', stage fail: this mesh is cursed");
  }
  for (int m = 0; m < 3; ++m)
    CHECK(s.meshes[m].primitives[0].find("POSITION")->values ==
          before.meshes[m].primitives[0].find("POSITION")->values);
}

TEST_CASE("cancellation throws Cancelled and leaves the scene unchanged") {
  const auto reg = test_registry();
  const auto spec = parse_pipeline(R"({"stages": [{"stage": "scale"}]})", reg, "x");
  Scene s = scene_of(3);
  Progress p;
  p.cancel.cancel();
  CHECK_THROWS_AS(run_pipeline(s, spec, reg, {}, p), Cancelled);
  CHECK(s.meshes[0].primitives[0].find("POSITION")->values[3] == 1.0);
}

TEST_CASE("a connectivity-changing stage's input becomes the reference of later stages") {
  const auto reg = test_registry();
  const auto spec = parse_pipeline(
      R"({"stages": [{"stage": "check_reference"}, {"stage": "drop_face"}, {"stage": "check_reference"}]})",
      reg, "x");
  Scene s = scene_of(1);
  const auto r = run_pipeline(s, spec, reg);
  CHECK(r.meshes[0].stages[0].metrics[0].second == -1.0);
  CHECK(r.meshes[0].stages[2].metrics[0].second == 2.0);
  CHECK(s.meshes[0].primitives[0].face_count() == 1);
}

TEST_CASE("non-triangle meshes pass through, progress reaches 1") {
  const auto reg = test_registry();
  const auto spec = parse_pipeline(R"({"stages": [{"stage": "scale"}]})", reg, "x");
  Scene s = scene_of(2);
  s.meshes[1].primitives[0].mode = PrimitiveMode::lines;
  double last = -1;
  Progress p;
  p.on_progress = [&](std::string_view, double f) {
    CHECK(f >= last - 1e-12);
    last = f;
  };
  const auto r = run_pipeline(s, spec, reg, {}, p);
  CHECK(!r.meshes[1].processed);
  CHECK(s.meshes[1].primitives[0].find("POSITION")->values[3] == 11.0);  // untouched
  CHECK(last == doctest::Approx(1.0));
}

TEST_CASE("progress: phases named 'NAME k/n' share one span evenly, repeated phases keep it") {
  const auto reg = test_registry();
  const auto spec = parse_pipeline(R"({"stages": [{"stage": "steps"}]})", reg, "x");
  Scene s = scene_of(1);
  std::vector<std::pair<std::string, double>> seen;
  Progress p;
  p.on_progress = [&](std::string_view phase, double f) {
    if (phase.rfind("mesh 0 'm0': steps: ", 0) == 0) seen.emplace_back(phase, f);
  };
  run_pipeline(s, spec, reg, {}, p);
  // setup takes half of the unit, the solve half of the rest, the rounds half of
  // what is left then: 0.75 + 0.125 * (k - 1 + f) / 4
  REQUIRE(seen.size() == 2 + 4 * 4);
  CHECK(seen[0].second == doctest::Approx(0.5));
  CHECK(seen[1].second == doctest::Approx(0.75));
  for (int k = 1; k <= 4; ++k) {
    const std::size_t at = 2 + 4 * static_cast<std::size_t>(k - 1);
    CHECK(seen[at].first == "mesh 0 'm0': steps: round " + std::to_string(k) + "/4");
    CHECK(seen[at].second == doctest::Approx(0.75 + 0.125 * (k - 1) / 4.0));
    CHECK(seen[at + 1].second == doctest::Approx(0.75 + 0.125 * (k - 0.5) / 4.0));
    CHECK(seen[at + 2].second == doctest::Approx(0.75 + 0.125 * k / 4.0));
    // the solver phase between rounds neither advances nor steps back
    CHECK(seen[at + 3].second == doctest::Approx(seen[at + 2].second));
  }
}

TEST_CASE("progress never steps back: stages with several phases, meshes in parallel") {
  const auto reg = test_registry();
  const auto spec =
      parse_pipeline(R"({"stages": [{"stage": "phases"}, {"stage": "phases"}]})", reg, "x");
  for (int threads : {1, 3}) {
    Scene s = scene_of(5);
    std::vector<double> seen;
    std::mutex m;
    Progress p;
    std::set<std::string> phases;
    p.on_progress = [&](std::string_view phase, double f) {
      std::lock_guard lock(m);
      seen.push_back(f);
      phases.emplace(phase);
    };
    PipelineOptions o;
    o.threads = threads;
    run_pipeline(s, spec, reg, o, p);
    REQUIRE(seen.size() >= 5 * 2 * 12);
    // "mesh K 'name': STAGE: PHASE", the stage named once
    CHECK(phases.count("mesh 0 'm0': phases: first") == 1);
    CHECK(phases.count("mesh 4 'm4': phases: second") == 1);
    CHECK(phases.count("mesh 2 'm2': phases") == 1);  // a phase named as the stage
    for (const auto& ph : phases) CHECK(ph.find("phases: phases") == std::string::npos);
    for (std::size_t i = 1; i < seen.size(); ++i) CHECK(seen[i] >= seen[i - 1]);
    CHECK(seen.back() == doctest::Approx(1.0));
  }
}

TEST_CASE("run steps: meshes are selected by name or index and scheduled largest first") {
  Scene scene = scene_of(4);
  // mesh 1: 4 triangles, mesh 2: 2, mesh 3: 4, mesh 0: 2 (ties keep mesh order)
  for (int m : {1, 3}) {
    Primitive& p = scene.meshes[static_cast<std::size_t>(m)].primitives[0];
    p.indices.insert(p.indices.end(), {0, 1, 2, 1, 3, 2});
  }
  PipelineOptions options;
  const std::vector<char> all = detail::select_meshes(scene, options);
  CHECK(all == std::vector<char>{1, 1, 1, 1});
  PipelineReport report;
  const std::vector<int> work = detail::schedule_meshes(scene, all, report);
  CHECK(work == std::vector<int>{1, 3, 0, 2});
  REQUIRE(report.meshes.size() == 4);
  CHECK(report.meshes[2].mesh == 2);
  CHECK(report.meshes[2].name == "m2");

  options.meshes = {"m2", "0"};
  const std::vector<char> some = detail::select_meshes(scene, options);
  CHECK(some == std::vector<char>{1, 0, 1, 0});
  PipelineReport report2;
  CHECK(detail::schedule_meshes(scene, some, report2) == std::vector<int>{0, 2});
  CHECK(report2.meshes.size() == 4);

  // a mesh without a surface is not scheduled
  scene.meshes[0].primitives[0].mode = PrimitiveMode::points;
  PipelineReport report3;
  CHECK(detail::schedule_meshes(scene, some, report3) == std::vector<int>{2});

  options.meshes = {"7"};
  CHECK_THROWS_AS(detail::select_meshes(scene, options), InvalidArgument);
}
