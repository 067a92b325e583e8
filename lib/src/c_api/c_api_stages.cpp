// C API: stages through the pipeline registry (fm_run_stage, fm_stage_*) and
// host-registered stages (fm_register_stage).
//
// An fm_mesh is handed to a stage as a one-mesh Scene: one triangle/polygon
// primitive per face group, vertices split where per-corner UVs differ (like
// a glTF export), UV layers as TEXCOORD_n streams and shapes as morph targets
// (POSITION displacements). Stages weld such meshes themselves (weld.hpp), so
// seams do not open. The result is read back per vertex/corner when the
// connectivity is unchanged, and rebuilt (coincident vertices merged)
// otherwise. Host stages get the reverse conversion.

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <shared_mutex>
#include <unordered_map>

#include "c_api/c_api_internal.hpp"
#include "c_api/c_api_stage_mesh.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/scene/scene.hpp"

using namespace fairmesh;
using namespace fairmesh::capi;

namespace {

// ------------------------------------------------------------------ registry

/// The process-wide registry: the built-in stages plus host stages. Strings
/// handed out to C are interned (never freed, stable addresses).
struct Registry {
  std::shared_mutex mutex;
  StageRegistry stages = StageRegistry::builtin();
  std::set<std::string, std::less<>> strings;
  const char* capabilities = nullptr;

  const char* intern(std::string_view s) {  // caller holds the unique lock
    auto it = strings.find(s);
    if (it == strings.end()) it = strings.emplace(s).first;
    return it->c_str();
  }
  void update_capabilities() {  // caller holds the unique lock
    std::string text = "optimizer";
    for (const auto& info : stages.stages()) text += "," + info.name;
    capabilities = intern(text);
  }
};

Registry& registry() {
  static Registry* r = [] {
    auto* p = new Registry;  // never destroyed: its strings outlive every caller
    p->update_capabilities();
    return p;
  }();
  return *r;
}

/// A copy of one stage's registration (so no lock is held while it runs).
std::optional<StageInfo> find_stage(const char* stage, const char* fn) {
  require(stage, fn, "stage");
  Registry& r = registry();
  std::shared_lock lock(r.mutex);
  if (const StageInfo* info = r.stages.find(stage)) return *info;
  const auto names = r.stages.names();
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  throw Unsupported(std::string(fn) + ": unknown stage '" + stage +
                    "' (this build has: " + (list.empty() ? std::string("no stages") : list) + ")");
}

std::string value_text(const OptionValue& v) {
  if (const bool* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  if (const long long* i = std::get_if<long long>(&v)) return std::to_string(*i);
  if (const double* d = std::get_if<double>(&v)) {
    char buffer[64];
    auto res = std::to_chars(buffer, buffer + sizeof buffer, *d);
    return std::string(buffer, res.ptr);
  }
  return std::get<std::string>(v);
}

OptionType option_type(std::int32_t t, const char* fn, const std::string& name) {
  switch (t) {
    case FM_OPTION_BOOLEAN:
      return OptionType::boolean;
    case FM_OPTION_INTEGER:
      return OptionType::integer;
    case FM_OPTION_NUMBER:
      return OptionType::number;
    case FM_OPTION_CHOICE:
      return OptionType::choice;
    case FM_OPTION_TEXT:
      return OptionType::text;
    default:
      throw InvalidArgument(std::string(fn) + ": option '" + name + "' has unknown type " +
                            std::to_string(t));
  }
}

std::int32_t c_type(OptionType t) {
  switch (t) {
    case OptionType::boolean:
      return FM_OPTION_BOOLEAN;
    case OptionType::integer:
      return FM_OPTION_INTEGER;
    case OptionType::number:
      return FM_OPTION_NUMBER;
    case OptionType::choice:
      return FM_OPTION_CHOICE;
    case OptionType::text:
      return FM_OPTION_TEXT;
  }
  return FM_OPTION_TEXT;
}

/// Parses "name=value,name=value" into string-valued options (the registry
/// converts and checks them).
StageOptions parse_options(const char* text, const std::string& where) {
  StageOptions given;
  if (text == nullptr) return given;
  auto trim = [](std::string_view s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return s;
  };
  std::string_view rest = trim(text);
  while (!rest.empty()) {
    const auto comma = rest.find(',');
    const std::string_view item = trim(rest.substr(0, comma));
    const auto eq = item.find('=');
    if (eq == std::string_view::npos || eq == 0)
      throw InvalidArgument(where + "expected name=value, got '" + std::string(item) + "'");
    const std::string name(trim(item.substr(0, eq)));
    if (given.count(name)) throw InvalidArgument(where + "option '" + name + "' given twice");
    given[name] = std::string(trim(item.substr(eq + 1)));
    if (comma == std::string_view::npos) break;
    rest = rest.substr(comma + 1);
  }
  return given;
}

// ------------------------------------------------------------------ host stages

}  // namespace

struct fm_stage_args {
  const StageOptions* options = nullptr;
  const Progress* progress = nullptr;
  StageReport* report = nullptr;
  std::string error;
  std::string stage;
};

namespace {

[[noreturn]] void throw_status(fm_status status, const std::string& message) {
  switch (status) {
    case FM_ERROR_INVALID_ARGUMENT:
      throw InvalidArgument(message);
    case FM_ERROR_INPUT:
      throw InputError(message);
    case FM_ERROR_OUTPUT:
      throw OutputError(message);
    case FM_ERROR_CANCELLED:
      throw Cancelled();
    case FM_ERROR_UNSUPPORTED:
      throw Unsupported(message);
    case FM_ERROR_OUT_OF_MEMORY:
      throw std::bad_alloc();
    default:
      throw ProcessingError(message);
  }
}

class HostStage : public Stage {
 public:
  HostStage(std::string name, bool changes, fm_stage_fn run, void* user, StageOptions options)
      : name_(std::move(name)),
        changes_(changes),
        run_(run),
        user_(user),
        options_(std::move(options)) {}
  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] bool changes_connectivity() const override { return changes_; }

  StageReport run(Mesh& mesh, const StageContext& context) const override {
    StageReport report;
    FromScene in = from_scene(mesh);
    fm_mesh m = in.mesh;
    Progress none;
    fm_stage_args args;
    args.options = &options_;
    args.progress = context.progress ? context.progress : &none;
    args.report = &report;
    args.stage = name_;
    const fm_status status = run_(&m, &args, user_);
    if (status != FM_OK)
      throw_status(status, args.error.empty() ? "host stage " + name_ + " failed (" +
                                                    fm_status_string(status) + ")"
                                              : args.error);
    args.progress->check();
    const bool same = m.vertex_count() == in.mesh.vertex_count() &&
                      m.face_sizes == in.mesh.face_sizes && m.indices == in.mesh.indices;
    if (!same) {
      if (!changes_)
        throw ProcessingError("host stage " + name_ +
                              " changed the connectivity but was registered without "
                              "changes_connectivity");
      std::vector<PrimitiveLayout> layout;
      Mesh rebuilt = to_scene(m, layout);
      std::vector<Primitive> keep;
      for (std::size_t p = 0; p < mesh.primitives.size(); ++p)
        if (std::find(in.primitives.begin(), in.primitives.end(), static_cast<int>(p)) ==
            in.primitives.end())
          keep.push_back(mesh.primitives[p]);
      mesh.primitives = std::move(rebuilt.primitives);
      for (auto& p : keep) mesh.primitives.push_back(std::move(p));
      mesh.weights.resize(m.shapes.size(), 0.0);
      return report;
    }
    // same connectivity: write positions, shape displacements and UVs back
    for (std::size_t slot = 0; slot < in.primitives.size(); ++slot) {
      Primitive& p = mesh.primitives[static_cast<std::size_t>(in.primitives[slot])];
      const auto& map = in.vertex_of[slot];
      AttributeStream* pos = p.find("POSITION");
      for (std::size_t i = 0; i < map.size(); ++i)
        for (int k = 0; k < 3; ++k)
          pos->values[3 * i + static_cast<std::size_t>(k)] = m.V(map[i], k);
      for (std::size_t t = 0; t < m.shapes.size() && t < p.targets.size(); ++t)
        if (AttributeStream* d = p.targets[t].find("POSITION"); d && d->components == 3)
          for (std::size_t i = 0; i < map.size() && i < d->count(); ++i)
            for (int k = 0; k < 3; ++k)
              d->values[3 * i + static_cast<std::size_t>(k)] =
                  m.shapes[t](map[i], k) - m.V(map[i], k);
      for (std::size_t l = 0; l < m.uvs.size(); ++l) {
        AttributeStream* uv = p.find("TEXCOORD_" + std::to_string(l));
        if (uv == nullptr || uv->components != 2) continue;
        const fm_attribute& a = m.uvs[l];
        for (std::size_t c = 0; c < p.indices.size(); ++c) {
          const std::int64_t fc = in.corner_of[slot][c];
          if (fc < 0) continue;
          const auto row = static_cast<Eigen::Index>(a.domain == FM_DOMAIN_VERTEX
                                                         ? m.indices[static_cast<std::size_t>(fc)]
                                                         : static_cast<std::size_t>(fc));
          for (int k = 0; k < 2; ++k)
            uv->values[2 * p.indices[c] + static_cast<std::size_t>(k)] = a.values(row, k);
        }
      }
    }
    return report;
  }

 private:
  std::string name_;
  bool changes_;
  fm_stage_fn run_;
  void* user_;
  StageOptions options_;
};

OptionValue parse_default(const OptionSpec& spec, const std::string& text, const char* fn) {
  const std::string what = std::string(fn) + ": option '" + spec.name + "' default '" + text + "' ";
  switch (spec.type) {
    case OptionType::boolean:
      if (text == "true" || text == "1" || text == "yes" || text == "on") return true;
      if (text == "false" || text == "0" || text == "no" || text == "off") return false;
      throw InvalidArgument(what + "is not a boolean");
    case OptionType::integer: {
      long long v = 0;
      auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
      if (ec != std::errc() || p != text.data() + text.size())
        throw InvalidArgument(what + "is not an integer");
      return v;
    }
    case OptionType::number: {
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || end != text.c_str() + text.size())
        throw InvalidArgument(what + "is not a number");
      return v;
    }
    default:
      return text;
  }
}

const OptionValue& arg(const fm_stage_args* args, const char* name, const char* fn) {
  require(args, fn, "args");
  require(name, fn, "name");
  auto it = args->options->find(std::string_view(name));
  if (it == args->options->end())
    throw InvalidArgument(std::string(fn) + ": stage " + args->stage + " has no option '" + name +
                          "'");
  return it->second;
}

}  // namespace

// ====================================================================== C functions

FM_API const char* fm_capabilities(void) {
  Registry& r = registry();
  std::shared_lock lock(r.mutex);
  return r.capabilities;
}

FM_API size_t fm_stage_count(void) {
  Registry& r = registry();
  std::shared_lock lock(r.mutex);
  return r.stages.stages().size();
}

FM_API fm_status fm_stage_name(size_t index, const char** name) {
  return guard([&] {
    require(name, "fm_stage_name", "name");
    *name = nullptr;
    Registry& r = registry();
    std::unique_lock lock(r.mutex);
    const auto& stages = r.stages.stages();
    if (index >= stages.size())
      throw InvalidArgument("fm_stage_name: stage " + str(index) + " does not exist (" +
                            str(stages.size()) + " stages)");
    *name = r.intern(stages[index].name);
  });
}

FM_API fm_status fm_option_spec_init(fm_option_spec* spec, size_t struct_size) {
  fm_option_spec d{};
  d.size = sizeof d;
  d.type = FM_OPTION_NUMBER;
  d.min = -HUGE_VAL;
  d.max = HUGE_VAL;
  return init_struct(spec, struct_size, d, "fm_option_spec_init");
}

FM_API fm_status fm_stage_info_init(fm_stage_info* info, size_t struct_size) {
  fm_stage_info d{};
  d.size = sizeof d;
  return init_struct(info, struct_size, d, "fm_stage_info_init");
}

FM_API fm_status fm_stage_definition_init(fm_stage_definition* definition, size_t struct_size) {
  fm_stage_definition d{};
  d.size = sizeof d;
  return init_struct(definition, struct_size, d, "fm_stage_definition_init");
}

FM_API fm_status fm_stage_get_info(const char* stage, fm_stage_info* info) {
  return guard([&] {
    const char* fn = "fm_stage_get_info";
    check_struct(info, fn, "info");
    const StageInfo s = *find_stage(stage, fn);
    const StageOptions defaults = [&] {
      Registry& r = registry();
      std::shared_lock lock(r.mutex);
      return r.stages.validate(s.name, {});
    }();
    const bool changes = s.create(defaults)->changes_connectivity();
    fm_stage_info out{};
    out.size = sizeof out;
    {
      Registry& r = registry();
      std::unique_lock lock(r.mutex);
      out.name = r.intern(s.name);
      out.summary = r.intern(s.summary);
    }
    out.option_count = s.options.size();
    out.changes_connectivity = changes ? 1 : 0;
    write_struct(info, out, fn, "info");
  });
}

FM_API fm_status fm_stage_option(const char* stage, size_t index, fm_option_spec* spec) {
  return guard([&] {
    const char* fn = "fm_stage_option";
    check_struct(spec, fn, "spec");
    const StageInfo s = *find_stage(stage, fn);
    if (index >= s.options.size())
      throw InvalidArgument(std::string(fn) + ": stage " + s.name + " has " +
                            str(s.options.size()) + " options, no option " + str(index));
    const OptionSpec& o = s.options[index];
    std::string choices;
    for (const auto& c : o.choices) choices += (choices.empty() ? "" : ",") + c;
    fm_option_spec out{};
    out.size = sizeof out;
    {
      Registry& r = registry();
      std::unique_lock lock(r.mutex);
      out.name = r.intern(o.name);
      out.help = r.intern(o.help);
      out.default_value = r.intern(value_text(o.default_value));
      out.choices = r.intern(choices);
    }
    out.type = c_type(o.type);
    out.min = o.min;
    out.max = o.max;
    out.min_exclusive = o.min_exclusive ? 1 : 0;
    write_struct(spec, out, fn, "spec");
  });
}

namespace fairmesh::capi {

StageInfo find_stage_info(const char* stage, const char* fn) {
  return *find_stage(stage, fn);
}

StageOptions validate_stage_options(const StageInfo& info, const StageOptions& given,
                                    const char* fn) {
  StageRegistry one;
  one.add(info);
  return one.validate(info.name, given, std::string(fn) + ": ");
}

namespace {
/// The steps as a spec, their registrations added to `registry` (once each).
PipelineSpec spec_of(const std::vector<StageInfo>& stages, const std::vector<StageOptions>& options,
                     StageRegistry& registry) {
  PipelineSpec spec;
  for (std::size_t i = 0; i < stages.size(); ++i) {
    if (!registry.find(stages[i].name)) registry.add(stages[i]);
    spec.steps.push_back({stages[i].name, options[i]});
  }
  return spec;
}
}  // namespace

void run_stages(fm_mesh& mesh, const std::vector<StageInfo>& stages,
                const std::vector<StageOptions>& options, const fm_mesh* reference,
                const Progress& progress, const char* fn) {
  const std::string where = std::string(fn) + ": ";
  StageRegistry registry;
  const PipelineSpec spec = spec_of(stages, options, registry);
  std::string names;
  for (const StageInfo& s : stages) names += (names.empty() ? "" : "+") + s.name;
  if (mesh.face_count() == 0) throw InputError(where + names + ": the mesh has no faces");
  std::vector<PrimitiveLayout> layout;
  Scene scene;
  scene.meshes.push_back(to_scene(mesh, layout));
  const Mesh input = scene.meshes[0];
  Scene reference_scene;
  PipelineOptions po;
  po.threads = 1;
  if (reference != nullptr) {
    if (reference->face_count() == 0)
      throw InputError(where + names + ": the reference mesh has no faces");
    std::vector<PrimitiveLayout> unused;
    reference_scene.meshes.push_back(to_scene(*reference, unused));
    po.reference = &reference_scene;
  }
  PipelineReport report;
  try {
    report = run_pipeline(scene, spec, registry, po, progress);
  } catch (const Cancelled&) {
    throw;
  } catch (const Error& e) {
    // "mesh 0 'fm_mesh', stage X: ..." -> "fm_run_stage: X: ..."
    std::string message = e.what();
    const std::string prefix = "mesh 0 'fm_mesh', stage ";
    if (message.rfind(prefix, 0) == 0) message = message.substr(prefix.size());
    message = where + message;
    try {
      std::rethrow_exception(std::current_exception());
    } catch (const Unsupported&) {
      throw Unsupported(message);
    } catch (const InvalidArgument&) {
      throw InvalidArgument(message);
    } catch (const InputError&) {
      throw InputError(message);
    } catch (const OutputError&) {
      throw OutputError(message);
    } catch (const Error&) {
      throw ProcessingError(message);
    }
  }
  progress.check();
  const Mesh& result = scene.meshes[0];
  fm_mesh next = mesh;  // commit only when everything succeeded
  if (kept_connectivity(result, input))
    read_back_same(next, result, layout);
  else
    read_back_rebuilt(next, result, layout);
  const std::vector<StageReport>& reports = report.meshes.at(0).stages;
  if (reports.size() == 1) {
    next.stage_report = report_json(reports[0]);
    next.stage_metrics = reports[0].metrics;
  } else {
    // one report for the whole call: every stage's metrics, notes and
    // warnings together, plus each stage's own report
    StageReport all;
    all.stage = names;
    nlohmann::json each = nlohmann::json::array();
    for (const StageReport& r : reports) {
      all.seconds += r.seconds;
      all.metrics.insert(all.metrics.end(), r.metrics.begin(), r.metrics.end());
      all.notes.insert(all.notes.end(), r.notes.begin(), r.notes.end());
      all.warnings.insert(all.warnings.end(), r.warnings.begin(), r.warnings.end());
      each.push_back(nlohmann::json::parse(report_json(r)));
    }
    nlohmann::json j = nlohmann::json::parse(report_json(all));
    j["stages"] = std::move(each);
    next.stage_report = j.dump();
    next.stage_metrics = all.metrics;
  }
  mesh = std::move(next);
}

}  // namespace fairmesh::capi

FM_API fm_status fm_run_stage(fm_mesh* mesh, const char* stage, const char* options,
                              fm_progress_fn progress, void* user_data) {
  return guard([&] {
    const char* fn = "fm_run_stage";
    require(mesh, fn, "mesh");
    StageInfo info = find_stage_info(stage, fn);
    const std::string where = std::string(fn) + ": ";
    StageRegistry one;
    one.add(info);
    StageOptions validated =
        one.validate(stage, parse_options(options, where + stage + ": "), where);
    run_stages(*mesh, {info}, {validated}, nullptr, make_progress(progress, user_data), fn);
  });
}

namespace {

/// A pipeline file's JSON parsed against the registry (built-in and host
/// stages), with a copy of each step's stage registration (so no lock is held
/// while the stages run).
struct ParsedPipeline {
  std::vector<StageInfo> infos;
  std::vector<StageOptions> options;
};

ParsedPipeline parse_c_pipeline(const char* json, const char* fn) {
  require(json, fn, "pipeline_json");
  Registry& r = registry();
  std::shared_lock lock(r.mutex);
  const PipelineSpec spec = parse_pipeline(json, r.stages, fn);
  ParsedPipeline p;
  for (const PipelineStep& step : spec.steps) {
    p.infos.push_back(*r.stages.find(step.stage));  // parse_pipeline found it
    p.options.push_back(step.options);
  }
  return p;
}

}  // namespace

FM_API fm_status fm_run_pipeline(fm_mesh* mesh, const char* pipeline_json, const fm_mesh* reference,
                                 fm_progress_fn progress, void* user_data) {
  return guard([&] {
    const char* fn = "fm_run_pipeline";
    require(mesh, fn, "mesh");
    const ParsedPipeline p = parse_c_pipeline(pipeline_json, fn);
    run_stages(*mesh, p.infos, p.options, reference, make_progress(progress, user_data), fn);
  });
}

FM_API fm_status fm_check_pipeline(const char* pipeline_json, int32_t with_reference) {
  return guard([&] {
    const char* fn = "fm_check_pipeline";
    const ParsedPipeline p = parse_c_pipeline(pipeline_json, fn);
    StageRegistry registry;
    const PipelineSpec spec = spec_of(p.infos, p.options, registry);
    const Scene stand_in;  // only whether there is a reference counts here
    PipelineOptions po;
    po.reference = with_reference ? &stand_in : nullptr;
    try {
      check_pipeline(spec, registry, po);
    } catch (const InvalidArgument& e) {
      throw InvalidArgument(std::string(fn) + ": " + e.what());
    }
  });
}

FM_API fm_status fm_mesh_get_stage_report(const fm_mesh* mesh, char* out, size_t capacity,
                                          size_t* length) {
  return guard([&] {
    const char* fn = "fm_mesh_get_stage_report";
    require(mesh, fn, "mesh");
    const std::string& r = mesh->stage_report;
    if (length) *length = r.size();
    if (out == nullptr && capacity == 0) return;
    require(out, fn, "out");
    check_capacity(capacity, r.size() + 1, fn, "out");
    std::memcpy(out, r.c_str(), r.size() + 1);
  });
}

FM_API fm_status fm_mesh_get_stage_metric(const fm_mesh* mesh, const char* name, double* value) {
  return guard([&] {
    const char* fn = "fm_mesh_get_stage_metric";
    require(mesh, fn, "mesh");
    require(name, fn, "name");
    require(value, fn, "value");
    for (const auto& [k, v] : mesh->stage_metrics)
      if (k == name) {
        *value = v;
        return;
      }
    throw InvalidArgument(std::string(fn) + ": the last stage report has no metric '" + name + "'");
  });
}

FM_API fm_status fm_register_stage(const fm_stage_definition* definition) {
  return guard([&] {
    const char* fn = "fm_register_stage";
    check_struct(definition, fn, "definition");
    const fm_stage_definition& d = *definition;
    require(d.name, fn, "definition->name");
    if (d.run == nullptr) throw InvalidArgument(std::string(fn) + ": definition->run is NULL");
    const std::string name = d.name;
    if (name.empty() || !std::all_of(name.begin(), name.end(), [](unsigned char c) {
          return std::islower(c) || std::isdigit(c) || c == '_';
        }))
      throw InvalidArgument(std::string(fn) + ": stage name '" + name +
                            "' must be lower-case letters, digits and '_'");
    if (d.option_count > 0) require(d.options, fn, "definition->options");
    StageInfo info;
    info.name = name;
    info.summary = d.summary ? d.summary : "";
    for (std::size_t i = 0; i < d.option_count; ++i) {
      const fm_option_spec& o = d.options[i];
      check_struct(&o, fn, "option spec");
      if (o.name == nullptr || *o.name == 0)
        throw InvalidArgument(std::string(fn) + ": option " + str(i) + " has no name");
      OptionSpec s;
      s.name = o.name;
      s.type = option_type(o.type, fn, s.name);
      s.help = o.help ? o.help : "";
      s.min = o.min;
      s.max = o.max;
      s.min_exclusive = o.min_exclusive != 0;
      if (s.type == OptionType::choice) {
        if (o.choices == nullptr || *o.choices == 0)
          throw InvalidArgument(std::string(fn) + ": choice option '" + s.name +
                                "' lists no choices");
        std::string_view rest = o.choices;
        while (!rest.empty()) {
          const auto comma = rest.find(',');
          s.choices.emplace_back(rest.substr(0, comma));
          if (comma == std::string_view::npos) break;
          rest = rest.substr(comma + 1);
        }
      }
      if (o.default_value == nullptr)
        throw InvalidArgument(std::string(fn) + ": option '" + s.name + "' has no default_value");
      s.default_value = parse_default(s, o.default_value, fn);
      info.options.push_back(std::move(s));
    }
    const bool changes = d.changes_connectivity != 0;
    const fm_stage_fn run = d.run;
    void* user = d.user_data;
    info.create = [name, changes, run, user](const StageOptions& options) {
      return std::make_unique<HostStage>(name, changes, run, user, options);
    };
    Registry& r = registry();
    std::unique_lock lock(r.mutex);
    r.stages.add(std::move(info));  // checks the name and the defaults
    r.update_capabilities();
  });
}

FM_API fm_status fm_stage_get_bool(const fm_stage_args* args, const char* name, int32_t* value) {
  return guard([&] {
    require(value, "fm_stage_get_bool", "value");
    const OptionValue& v = arg(args, name, "fm_stage_get_bool");
    const bool* b = std::get_if<bool>(&v);
    if (!b)
      throw InvalidArgument(std::string("fm_stage_get_bool: option '") + name +
                            "' is not a boolean");
    *value = *b ? 1 : 0;
  });
}

FM_API fm_status fm_stage_get_integer(const fm_stage_args* args, const char* name, int64_t* value) {
  return guard([&] {
    require(value, "fm_stage_get_integer", "value");
    const OptionValue& v = arg(args, name, "fm_stage_get_integer");
    const long long* i = std::get_if<long long>(&v);
    if (!i)
      throw InvalidArgument(std::string("fm_stage_get_integer: option '") + name +
                            "' is not an integer");
    *value = *i;
  });
}

FM_API fm_status fm_stage_get_number(const fm_stage_args* args, const char* name, double* value) {
  return guard([&] {
    require(value, "fm_stage_get_number", "value");
    const OptionValue& v = arg(args, name, "fm_stage_get_number");
    if (const double* d = std::get_if<double>(&v))
      *value = *d;
    else if (const long long* i = std::get_if<long long>(&v))
      *value = static_cast<double>(*i);
    else
      throw InvalidArgument(std::string("fm_stage_get_number: option '") + name +
                            "' is not a number");
  });
}

FM_API fm_status fm_stage_get_string(const fm_stage_args* args, const char* name,
                                     const char** value) {
  return guard([&] {
    require(value, "fm_stage_get_string", "value");
    const OptionValue& v = arg(args, name, "fm_stage_get_string");
    const std::string* s = std::get_if<std::string>(&v);
    if (!s)
      throw InvalidArgument(std::string("fm_stage_get_string: option '") + name +
                            "' is not a string");
    *value = s->c_str();
  });
}

FM_API fm_status fm_stage_report_progress(const fm_stage_args* args, const char* phase,
                                          double fraction) {
  return guard([&] {
    require(args, "fm_stage_report_progress", "args");
    args->progress->report(phase ? phase : "", std::clamp(fraction, 0.0, 1.0));
    args->progress->check();
  });
}

FM_API fm_status fm_stage_add_metric(const fm_stage_args* args, const char* name, double value) {
  return guard([&] {
    require(args, "fm_stage_add_metric", "args");
    require(name, "fm_stage_add_metric", "name");
    args->report->metric(name, value);
  });
}

FM_API fm_status fm_stage_set_error(const fm_stage_args* args, const char* message) {
  return guard([&] {
    require(args, "fm_stage_set_error", "args");
    require(message, "fm_stage_set_error", "message");
    const_cast<fm_stage_args*>(args)->error = message;
  });
}

FM_API fm_status fm_mesh_get_face_groups(const fm_mesh* mesh, int32_t* out, size_t capacity) {
  return guard([&] {
    const char* fn = "fm_mesh_get_face_groups";
    require(mesh, fn, "mesh");
    require(out, fn, "out");
    check_capacity(capacity, mesh->face_count(), fn, "out");
    for (std::size_t f = 0; f < mesh->face_count(); ++f)
      out[f] = mesh->face_groups.empty() ? 0 : mesh->face_groups[f];
  });
}

FM_API fm_status fm_mesh_set_faces(fm_mesh* mesh, const double* positions, size_t vertex_count,
                                   const uint32_t* face_sizes, size_t face_count,
                                   const uint32_t* indices, size_t index_count) {
  return guard([&] {
    const char* fn = "fm_mesh_set_faces";
    require(mesh, fn, "mesh");
    std::unique_ptr<fm_mesh> n =
        make_mesh(positions, vertex_count, face_sizes, face_count, indices, index_count, fn);
    fm_mesh& m = *mesh;
    const bool same_vertices = n->vertex_count() == m.vertex_count();
    const bool same_corners = n->face_sizes == m.face_sizes;
    const bool same_faces = n->face_count() == m.face_count();
    std::vector<fm_attribute> uvs;
    for (const auto& uv : m.uvs)
      if ((uv.domain == FM_DOMAIN_VERTEX && same_vertices) ||
          (uv.domain == FM_DOMAIN_CORNER && same_corners))
        uvs.push_back(uv);
    if (uvs.size() != m.uvs.size()) uvs.clear();  // layer numbers must stay consistent
    m.V = std::move(n->V);
    m.face_sizes = std::move(n->face_sizes);
    m.indices = std::move(n->indices);
    m.uvs = std::move(uvs);
    if (m.normals && !((m.normals->domain == FM_DOMAIN_VERTEX && same_vertices) ||
                       (m.normals->domain == FM_DOMAIN_CORNER && same_corners)))
      m.normals.reset();
    if (!same_vertices) {
      m.shapes.clear();
      m.locks.clear();
    }
    if (!same_faces) m.face_groups.clear();
  });
}
