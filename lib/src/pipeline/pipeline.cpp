// Stage registry, option validation, pipeline files and the parallel pipeline
// runner.

#include "fairmesh/pipeline/pipeline.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <exception>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "fairmesh/core/error.hpp"
#include "pipeline/option_table.hpp"
#include "pipeline/run_steps.hpp"

namespace fairmesh {

namespace {

using json = nlohmann::json;
using detail::check_value;
using detail::join_names;
using detail::schedule_meshes;
using detail::select_meshes;

OptionValue from_json(const json& j, const std::string& where) {
  if (j.is_boolean()) return j.get<bool>();
  if (j.is_number_integer()) return j.get<long long>();
  if (j.is_number_unsigned()) return static_cast<long long>(j.get<unsigned long long>());
  if (j.is_number_float()) return j.get<double>();
  if (j.is_string()) return j.get<std::string>();
  throw InvalidArgument(where + "must be a boolean, number or string (got " +
                        std::string(j.type_name()) + ")");
}

json to_json_value(const OptionValue& v) {
  return std::visit([](const auto& x) { return json(x); }, v);
}

// Re-throws the current exception with a context prefix, keeping its type.
[[noreturn]] void rethrow_with(std::exception_ptr e, const std::string& prefix) {
  try {
    std::rethrow_exception(e);
  } catch (const Cancelled&) {
    throw;
  } catch (const InvalidArgument& x) {
    throw InvalidArgument(prefix + x.what());
  } catch (const InputError& x) {
    throw InputError(prefix + x.what());
  } catch (const OutputError& x) {
    throw OutputError(prefix + x.what());
  } catch (const SolverError& x) {
    throw SolverError(prefix + x.what());
  } catch (const ProcessingError& x) {
    throw ProcessingError(prefix + x.what());
  } catch (const std::bad_alloc&) {
    throw ProcessingError(prefix + "out of memory");
  } catch (const std::exception& x) {
    throw ProcessingError(prefix + x.what());
  }
}

}  // namespace

// ------------------------------------------------------------------ registry

void StageRegistry::add(StageInfo info) {
  if (info.name.empty()) throw InvalidArgument("stage registry: a stage needs a name");
  if (find(info.name))
    throw InvalidArgument("stage registry: stage '" + info.name + "' is already registered");
  if (!info.create)
    throw InvalidArgument("stage registry: stage '" + info.name + "' has no factory");
  for (const auto& o : info.options)
    check_value(o, o.default_value, "stage registry: " + info.name + ": default of ");
  stages_.push_back(std::move(info));
}

const StageInfo* StageRegistry::find(std::string_view name) const {
  for (const auto& s : stages_)
    if (s.name == name) return &s;
  return nullptr;
}

std::vector<std::string> StageRegistry::names() const {
  std::vector<std::string> n;
  for (const auto& s : stages_) n.push_back(s.name);
  return n;
}

StageOptions StageRegistry::validate(std::string_view stage, const StageOptions& given,
                                     std::string_view context) const {
  const std::string where = std::string(context);
  const StageInfo* info = find(stage);
  if (!info)
    throw InvalidArgument(where + "unknown stage '" + std::string(stage) +
                          "' (accepted: " + join_names(names()) + ")");
  const std::string prefix = where + std::string(stage) + ": ";
  StageOptions out;
  for (const auto& [name, value] : given) {
    auto it = std::find_if(info->options.begin(), info->options.end(),
                           [&key = name](const OptionSpec& o) { return o.name == key; });
    if (it == info->options.end()) {
      std::vector<std::string> accepted;
      for (const auto& o : info->options) accepted.push_back(o.name);
      throw InvalidArgument(prefix + "unknown option '" + name + "' (accepted: " +
                            (accepted.empty() ? std::string("none") : join_names(accepted)) + ")");
    }
    out[name] = check_value(*it, value, prefix);
  }
  for (const auto& o : info->options)
    if (!out.count(o.name)) out[o.name] = check_value(o, o.default_value, prefix);
  return out;
}

std::unique_ptr<Stage> StageRegistry::create(std::string_view stage,
                                             const StageOptions& given) const {
  const StageOptions validated = validate(stage, given);
  return find(stage)->create(validated);
}

// ------------------------------------------------------------------ option access

namespace {
const OptionValue& option(const StageOptions& o, std::string_view name) {
  auto it = o.find(name);
  if (it == o.end()) throw InvalidArgument("stage option '" + std::string(name) + "' is missing");
  return it->second;
}
}  // namespace

double option_number(const StageOptions& o, std::string_view name) {
  const OptionValue& v = option(o, name);
  if (const double* d = std::get_if<double>(&v)) return *d;
  if (const long long* i = std::get_if<long long>(&v)) return static_cast<double>(*i);
  throw InvalidArgument("stage option '" + std::string(name) + "' is not a number");
}
long long option_integer(const StageOptions& o, std::string_view name) {
  const OptionValue& v = option(o, name);
  if (const long long* i = std::get_if<long long>(&v)) return *i;
  throw InvalidArgument("stage option '" + std::string(name) + "' is not an integer");
}
bool option_bool(const StageOptions& o, std::string_view name) {
  const OptionValue& v = option(o, name);
  if (const bool* b = std::get_if<bool>(&v)) return *b;
  throw InvalidArgument("stage option '" + std::string(name) + "' is not a boolean");
}
const std::string& option_string(const StageOptions& o, std::string_view name) {
  const OptionValue& v = option(o, name);
  if (const std::string* s = std::get_if<std::string>(&v)) return *s;
  throw InvalidArgument("stage option '" + std::string(name) + "' is not a string");
}

// ------------------------------------------------------------------ pipeline files

PipelineSpec parse_pipeline(std::string_view text, const StageRegistry& registry,
                            std::string_view source) {
  const std::string src = std::string(source) + ": ";
  json doc;
  try {
    doc = json::parse(text.begin(), text.end());
  } catch (const json::exception& e) {  // parse_error, also out_of_range (a number like 1e999)
    std::string msg = e.what();
    if (auto p = msg.find("parse error"); p != std::string::npos)
      msg = msg.substr(p);
    else if (auto q = msg.find("] "); q != std::string::npos)
      msg = msg.substr(q + 2);
    throw InvalidArgument(src + "invalid JSON: " + msg);
  }
  if (!doc.is_object())
    throw InvalidArgument(src + "a pipeline file must be a JSON object with a \"stages\" array");
  static const std::vector<std::string> top_keys = {"stages", "name", "description", "comment"};
  for (auto it = doc.begin(); it != doc.end(); ++it)
    if (std::find(top_keys.begin(), top_keys.end(), it.key()) == top_keys.end())
      throw InvalidArgument(src + "unknown key \"" + it.key() +
                            "\" (accepted: " + join_names(top_keys) + ")");
  for (const char* k : {"name", "description", "comment"})
    if (doc.contains(k) && !doc[k].is_string())
      throw InvalidArgument(src + "\"" + k + "\" must be a string");
  if (!doc.contains("stages") || !doc["stages"].is_array())
    throw InvalidArgument(src + "\"stages\" must be an array of stage objects");
  if (doc["stages"].empty()) throw InvalidArgument(src + "\"stages\" is empty");
  PipelineSpec spec;
  int index = 0;
  for (const json& s : doc["stages"]) {
    ++index;
    const std::string where = src + "stage " + std::to_string(index) + ": ";
    if (!s.is_object())
      throw InvalidArgument(where + "must be an object like {\"stage\": \"denoise\"}");
    if (!s.contains("stage") || !s["stage"].is_string())
      throw InvalidArgument(
          where + "needs a \"stage\" name (accepted: " + join_names(registry.names()) + ")");
    const std::string name = s["stage"].get<std::string>();
    StageOptions given;
    for (auto it = s.begin(); it != s.end(); ++it) {
      if (it.key() == "stage") continue;
      given[it.key()] = from_json(it.value(), where + name + ": option '" + it.key() + "' ");
    }
    spec.steps.push_back({name, registry.validate(name, given, where)});
  }
  return spec;
}

PipelineStep parse_step(std::string_view text, const StageRegistry& registry) {
  const std::string where = "stage step '" + std::string(text) + "': ";
  const auto colon = text.find(':');
  const std::string name(text.substr(0, colon));
  StageOptions given;
  if (colon != std::string_view::npos) {
    std::string_view rest = text.substr(colon + 1);
    while (!rest.empty()) {
      const auto comma = rest.find(',');
      const std::string_view item = rest.substr(0, comma);
      const auto eq = item.find('=');
      if (eq == std::string_view::npos || eq == 0)
        throw InvalidArgument(where + "expected option=value, got '" + std::string(item) + "'");
      given[std::string(item.substr(0, eq))] = std::string(item.substr(eq + 1));
      if (comma == std::string_view::npos) break;
      rest = rest.substr(comma + 1);
    }
  }
  return {name, registry.validate(name, given, where)};
}

std::string to_json(const PipelineSpec& spec) {
  json stages = json::array();
  for (const auto& step : spec.steps) {
    json s = {{"stage", step.stage}};
    for (const auto& [k, v] : step.options) s[k] = to_json_value(v);
    stages.push_back(std::move(s));
  }
  return json{{"stages", stages}}.dump(2, ' ', false, json::error_handler_t::replace);
}

// ------------------------------------------------------------------ reports

std::string PipelineReport::to_json() const {
  json meshes_j = json::array();
  for (const auto& m : meshes) {
    json stages_j = json::array();
    for (const auto& s : m.stages) {
      json metrics = json::object(), notes = json::object();
      for (const auto& [k, v] : s.metrics) metrics[k] = std::isfinite(v) ? json(v) : json(nullptr);
      for (const auto& [k, v] : s.notes) notes[k] = v;
      stages_j.push_back({{"stage", s.stage},
                          {"seconds", s.seconds},
                          {"metrics", metrics},
                          {"notes", notes},
                          {"warnings", s.warnings}});
    }
    meshes_j.push_back(
        {{"mesh", m.mesh}, {"name", m.name}, {"processed", m.processed}, {"stages", stages_j}});
  }
  return json{
      {"seconds", seconds}, {"threads", threads}, {"warnings", warnings}, {"meshes", meshes_j}}
      .dump(2, ' ', false, json::error_handler_t::replace);
}

// ------------------------------------------------------------------ runner

namespace {
// Stage i needs a reference surface it does not get: the error of check_pipeline().
[[noreturn]] void no_reference(std::size_t i, const Stage& stage) {
  throw InvalidArgument("pipeline: stage " + std::to_string(i + 1) + " '" + stage.name() +
                        "' needs a reference surface: give it one (e.g. target=FILE) or "
                        "run it after a stage that changes the connectivity");
}

using Clock = std::chrono::steady_clock;

/// Checks a prepared pipeline: no null stage, and a reference for every stage that needs
/// one (prepared with a reference the run may not give, or put together by hand).
void check_prepared(const std::vector<std::shared_ptr<const Stage>>& stages,
                    const PipelineOptions& options) {
  for (std::size_t i = 0; i < stages.size(); ++i)
    if (!stages[i]) throw InvalidArgument("pipeline: stage " + std::to_string(i + 1) + " is null");
  bool has_reference = options.reference != nullptr;
  for (std::size_t i = 0; i < stages.size(); ++i) {
    if (stages[i]->needs_reference() && !has_reference) no_reference(i, *stages[i]);
    has_reference = has_reference || stages[i]->changes_connectivity();
  }
}

}  // namespace

}  // namespace fairmesh

namespace fairmesh::detail {

std::vector<char> select_meshes(const Scene& scene, const PipelineOptions& options) {
  const int n = static_cast<int>(scene.meshes.size());
  std::vector<char> selected(static_cast<std::size_t>(n), options.meshes.empty() ? 1 : 0);
  for (const auto& sel : options.meshes) {
    bool found = false;
    int index = -1;
    auto [p, ec] = std::from_chars(sel.data(), sel.data() + sel.size(), index);
    if (ec == std::errc() && p == sel.data() + sel.size() && index >= 0 && index < n) {
      selected[static_cast<std::size_t>(index)] = 1;
      found = true;
    }
    for (int m = 0; m < n; ++m)
      if (scene.meshes[static_cast<std::size_t>(m)].name == sel) {
        selected[static_cast<std::size_t>(m)] = 1;
        found = true;
      }
    if (!found)
      throw InvalidArgument("mesh selection '" + sel +
                            "': no mesh with that name or index (the scene has " +
                            std::to_string(n) + " meshes)");
  }
  return selected;
}

std::vector<int> schedule_meshes(const Scene& scene, const std::vector<char>& selected,
                                 PipelineReport& report) {
  const int n = static_cast<int>(scene.meshes.size());
  std::vector<int> work;
  report.meshes.resize(static_cast<std::size_t>(n));
  for (int m = 0; m < n; ++m) {
    auto& r = report.meshes[static_cast<std::size_t>(m)];
    r.mesh = m;
    r.name = scene.meshes[static_cast<std::size_t>(m)].name;
    const auto& prims = scene.meshes[static_cast<std::size_t>(m)].primitives;
    const bool has_surface =
        std::any_of(prims.begin(), prims.end(), [](const Primitive& p) { return p.is_surface(); });
    if (selected[static_cast<std::size_t>(m)] && has_surface) work.push_back(m);
  }
  std::vector<std::size_t> cost(static_cast<std::size_t>(n), 0);
  for (int m : work)
    for (const auto& p : scene.meshes[static_cast<std::size_t>(m)].primitives)
      if (p.is_surface()) cost[static_cast<std::size_t>(m)] += p.face_count();
  std::stable_sort(work.begin(), work.end(), [&](int a, int b) {
    return cost[static_cast<std::size_t>(a)] > cost[static_cast<std::size_t>(b)];
  });
  return work;
}

}  // namespace fairmesh::detail

namespace fairmesh {

namespace {

/// One run of the stages over the scheduled meshes: the shared state of the workers.
class PipelineRun {
 public:
  PipelineRun(const Scene& scene, const std::vector<std::shared_ptr<const Stage>>& stages,
              const PipelineOptions& options, const Progress& progress, std::vector<int> work,
              PipelineReport& report, int stage_threads)
      : scene_(scene),
        stages_(stages),
        options_(options),
        progress_(progress),
        report_(report),
        stage_threads_(stage_threads),
        work(std::move(work)),
        units_(static_cast<double>(this->work.size() * stages.size())),
        running_(this->work.size()),
        results(this->work.size()),
        errors(this->work.size()),
        failed_stage(this->work.size()) {}

  /// Takes work items until none is left.
  void worker() {
    for (;;) {
      const std::size_t w = next_.fetch_add(1);
      if (w >= work.size()) return;
      run_mesh(w);
    }
  }

 private:
  /// Progress of the running (mesh, stage) unit of each work item. Stages report
  /// a sequence of named phases (topology, assembly, solve, ...), each going from
  /// 0 to 1, without knowing their share of the stage. Each phase seen for the
  /// first time is given half of what remains of the unit (a phase reported
  /// again, as the solver's between repair rounds, keeps the span it had), so
  /// the unit's fraction grows with every report, never reaches 1 before the
  /// stage returns, and the overall fraction (finished units plus the running
  /// ones) never steps back, also with meshes in parallel. Phases named
  /// "NAME k/n" are step k of n of one phase NAME: their span is shared evenly
  /// (improve's repair rounds and polish sweeps advance the bar step by step).
  struct Running {
    std::string phase;
    std::set<std::string, std::less<>> seen;
    double fraction = 0.0, base = 0.0, span = 0.0;
  };

  /// "NAME k/n" -> NAME and (k - 1 + local) / n; other phases as they are.
  static std::pair<std::string_view, double> step_of(std::string_view sub, double local) {
    const auto space = sub.rfind(' '), slash = sub.rfind('/');
    if (space == std::string_view::npos || slash == std::string_view::npos || slash < space)
      return {sub, local};
    int k = 0, n = 0;
    const char* first = sub.data() + space + 1;
    const auto [kp, ke] = std::from_chars(first, sub.data() + slash, k);
    const auto [np, ne] = std::from_chars(sub.data() + slash + 1, sub.data() + sub.size(), n);
    if (ke != std::errc() || ne != std::errc() || kp != sub.data() + slash ||
        np != sub.data() + sub.size() || k < 1 || n < 1 || k > n)
      return {sub, local};
    return {sub.substr(0, space), (k - 1 + std::clamp(local, 0.0, 1.0)) / n};
  }

  void emit(std::size_t w, const std::string& phase, std::string_view sub, double local) {
    if (!progress_.on_progress) return;
    std::lock_guard lock(mutex_);
    Running& r = running_[w];
    const auto [name, within] = step_of(sub, local);
    if (name != r.phase && r.seen.insert(std::string(name)).second) {
      r.phase = std::string(name);
      r.base = r.fraction;
      r.span = 0.5 * (1.0 - r.fraction);
    }
    if (name == r.phase)
      r.fraction = std::max(r.fraction, r.base + r.span * std::clamp(within, 0.0, 1.0));
    double sum = done_units_;
    for (const Running& u : running_) sum += u.fraction;
    progress_.report(phase, units_ > 0 ? std::min(1.0, sum / units_) : 1.0);
  }

  void log(std::string_view line) {
    if (!options_.log) return;
    std::lock_guard lock(mutex_);
    options_.log(line);
  }

  /// Runs every stage on a copy of work item w's mesh; keeps the result or the error.
  void run_mesh(std::size_t w) {
    const int m = work[w];
    Mesh mesh = scene_.meshes[static_cast<std::size_t>(m)];
    std::unique_ptr<Mesh> reference;
    if (options_.reference)
      reference = std::make_unique<Mesh>(options_.reference->meshes[static_cast<std::size_t>(m)]);
    const std::string label =
        "mesh " + std::to_string(m) + (mesh.name.empty() ? "" : " '" + mesh.name + "'");
    std::size_t s = 0;
    try {
      for (; s < stages_.size(); ++s) run_stage(w, *stages_[s], label, mesh, reference);
      results[w] = std::move(mesh);
    } catch (...) {
      errors[w] = std::current_exception();
      if (s < stages_.size()) failed_stage[w] = stages_[s]->name();
    }
  }

  void run_stage(std::size_t w, const Stage& stage, const std::string& label, Mesh& mesh,
                 std::unique_ptr<Mesh>& reference) {
    progress_.check();
    const std::string phase = label + ": " + stage.name();
    Progress local;
    local.cancel = progress_.cancel;
    const std::string own_prefix = stage.name() + ": ";
    local.on_progress = [&](std::string_view p, double f) {
      // library phases may carry the stage's name already ("denoise: topology",
      // "simplify")
      if (p.substr(0, own_prefix.size()) == own_prefix) p.remove_prefix(own_prefix.size());
      emit(w, p == stage.name() ? phase : phase + ": " + std::string(p), p, f);
    };
    const StageContext ctx{&local, reference.get(), stage_threads_,
                           [this](std::string_view line) { log(line); }};
    // a connectivity-changing stage's input is the reference of later stages
    std::unique_ptr<Mesh> next_reference;
    if (stage.changes_connectivity()) next_reference = std::make_unique<Mesh>(mesh);
    const auto ts = Clock::now();
    StageReport r = stage.run(mesh, ctx);
    if (next_reference) reference = std::move(next_reference);
    r.stage = stage.name();
    r.seconds = std::chrono::duration<double>(Clock::now() - ts).count();
    {
      std::lock_guard lock(mutex_);
      done_units_ += 1.0;
      running_[w] = {};
      report_.meshes[static_cast<std::size_t>(work[w])].stages.push_back(std::move(r));
    }
    log(phase + " done");
  }

  const Scene& scene_;
  const std::vector<std::shared_ptr<const Stage>>& stages_;
  const PipelineOptions& options_;
  const Progress& progress_;
  PipelineReport& report_;
  const int stage_threads_;

 public:
  const std::vector<int> work;

 private:
  std::mutex mutex_;    // guards running_, done_units_, report_ and the log
  const double units_;  // each (mesh, stage) is one unit of work
  double done_units_ = 0.0;
  std::vector<Running> running_;
  std::atomic<std::size_t> next_{0};

 public:
  std::vector<Mesh> results;
  std::vector<std::exception_ptr> errors;
  std::vector<std::string> failed_stage;
};

/// Rethrows the error of the lowest-numbered failing mesh, whatever the schedule was.
void rethrow_first_error(const Scene& scene, const PipelineRun& run) {
  const std::vector<int>& work = run.work;
  std::vector<std::size_t> by_mesh(work.size());
  for (std::size_t w = 0; w < work.size(); ++w) by_mesh[w] = w;
  std::sort(by_mesh.begin(), by_mesh.end(),
            [&](std::size_t a, std::size_t b) { return work[a] < work[b]; });
  for (std::size_t w : by_mesh)
    if (run.errors[w]) {
      const int m = work[w];
      const auto& name = scene.meshes[static_cast<std::size_t>(m)].name;
      rethrow_with(run.errors[w],
                   "mesh " + std::to_string(m) + (name.empty() ? "" : " '" + name + "'") +
                       (run.failed_stage[w].empty() ? "" : ", stage " + run.failed_stage[w]) +
                       ": ");
    }
}
}  // namespace

PreparedPipeline prepare_pipeline(const PipelineSpec& spec, const StageRegistry& registry,
                                  const PipelineOptions& options) {
  PreparedPipeline prepared;
  bool reference = options.reference != nullptr;
  for (std::size_t i = 0; i < spec.steps.size(); ++i) {
    std::shared_ptr<const Stage> stage =
        registry.create(spec.steps[i].stage, spec.steps[i].options);
    if (stage->needs_reference() && !reference) no_reference(i, *stage);
    reference = reference || stage->changes_connectivity();
    prepared.stages.push_back(std::move(stage));
  }
  return prepared;
}

void check_pipeline(const PipelineSpec& spec, const StageRegistry& registry,
                    const PipelineOptions& options) {
  prepare_pipeline(spec, registry, options);
}

PipelineReport run_pipeline(Scene& scene, const PipelineSpec& spec, const StageRegistry& registry,
                            const PipelineOptions& options, const Progress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  if (options.threads < 0)
    throw InvalidArgument("pipeline: threads must be 0 (all cores) or positive");
  PipelineReport report =
      run_pipeline(scene, prepare_pipeline(spec, registry, options), options, progress);
  // the stages' creation (files they read) counts too
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

FaceCountEstimate estimate_faces(const PreparedPipeline& pipeline, std::size_t faces) {
  FaceCountEstimate e{static_cast<double>(faces), static_cast<double>(faces)};
  for (const auto& stage : pipeline.stages)
    if (stage) e = stage->estimate_faces(e);
  return e;
}

PipelineReport run_pipeline(Scene& scene, const PreparedPipeline& pipeline,
                            const PipelineOptions& options, const Progress& progress) {
  const auto t0 = Clock::now();
  if (options.threads < 0)
    throw InvalidArgument("pipeline: threads must be 0 (all cores) or positive");
  const std::vector<std::shared_ptr<const Stage>>& stages = pipeline.stages;
  check_prepared(stages, options);
  const std::vector<char> selected = select_meshes(scene, options);
  if (options.reference && options.reference->meshes.size() != scene.meshes.size())
    throw InvalidArgument("the reference has " + std::to_string(options.reference->meshes.size()) +
                          " meshes, the scene " + std::to_string(scene.meshes.size()));
  PipelineReport report;
  report.warnings = scene.warnings;
  std::vector<int> work = schedule_meshes(scene, selected, report);
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int threads = std::max(
      1, std::min(options.threads > 0 ? options.threads : hw, static_cast<int>(work.size())));
  report.threads = threads;
  // Threads inside each stage: the share of the requested threads left per
  // concurrently processed mesh (0 = all cores when the caller did not limit
  // them and meshes run one at a time).
  const int stage_threads = options.threads > 0 ? std::max(1, options.threads / threads)
                            : threads > 1       ? 1
                                                : 0;

  PipelineRun run(scene, stages, options, progress, std::move(work), report, stage_threads);
  if (threads == 1) {
    run.worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back([&run] { run.worker(); });
    for (auto& t : pool) t.join();
  }
  progress.check();
  rethrow_first_error(scene, run);
  // All succeeded: commit the results.
  for (std::size_t w = 0; w < run.work.size(); ++w) {
    scene.meshes[static_cast<std::size_t>(run.work[w])] = std::move(run.results[w]);
    report.meshes[static_cast<std::size_t>(run.work[w])].processed = true;
  }
  report.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  if (progress.on_progress) progress.report("done", 1.0);
  return report;
}

}  // namespace fairmesh
