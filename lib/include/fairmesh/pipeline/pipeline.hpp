#pragma once
// Stages and pipelines: an ordered list of stages (denoise, simplify, improve,
// subdivide, ...) run over every mesh of a scene, in parallel across meshes,
// with progress, cancellation and a report per stage and mesh.
//
//   StageRegistry registry = StageRegistry::builtin();
//   PipelineSpec spec = parse_pipeline(R"({"stages": [{"stage": "denoise", "strength": 0.3}]})",
//                                      registry, "inline");
//   PipelineReport report = run_pipeline(scene, spec, registry, {.threads = 0});
//
// Stages are registered explicitly (StageRegistry::add); a host may add its own.

#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "fairmesh/core/progress.hpp"
#include "fairmesh/scene/scene.hpp"

namespace fairmesh {

/// A stage option's value: boolean, integer, number or string.
using OptionValue = std::variant<bool, long long, double, std::string>;
/// Options of one stage by name (validated: every option present, typed, in range).
using StageOptions = std::map<std::string, OptionValue, std::less<>>;

enum class OptionType { boolean, integer, number, choice, text };

/// Declares one option of a stage: its type, default, range and help text. The
/// registry validates pipeline files and command lines against these.
struct OptionSpec {
  std::string name;
  OptionType type = OptionType::number;
  std::string help;
  OptionValue default_value = 0.0;
  double min = -std::numeric_limits<double>::infinity();  ///< integer/number: inclusive
  double max = std::numeric_limits<double>::infinity();   ///< integer/number: inclusive
  bool min_exclusive = false;                             ///< number: min itself not allowed
  std::vector<std::string> choices;                       ///< choice: accepted strings
};

/// Named numbers and notes a stage reports for one mesh.
struct StageReport {
  std::string stage;
  std::vector<std::pair<std::string, double>> metrics;     ///< e.g. {"volume_change_percent", 0.02}
  std::vector<std::pair<std::string, std::string>> notes;  ///< e.g. {"solver", "cholmod"}
  std::vector<std::string> warnings;
  double seconds = 0;

  void metric(std::string name, double value) { metrics.emplace_back(std::move(name), value); }
  void note(std::string name, std::string value) {
    notes.emplace_back(std::move(name), std::move(value));
  }
};

struct StageContext {
  const Progress* progress = nullptr;
  /// The mesh before the most recent connectivity-changing stage of this
  /// pipeline (e.g. the dense mesh before `simplify`), or null. `improve` uses
  /// it as the reference surface.
  const Mesh* reference = nullptr;
  /// Threads the stage may use (0 = all cores): PipelineOptions::threads divided
  /// by the meshes processed concurrently, at least 1; 1 when meshes run in
  /// parallel on all cores.
  int threads = 0;
  /// Log sink (thread-safe); may be empty.
  std::function<void(std::string_view)> log;
};

/// One processing stage, configured by its options. run() must be callable
/// concurrently on different meshes.
/// Range of a stage's output face count (triangles) for a given input count,
/// for plans and dry runs (Stage::estimate_faces).
struct FaceCountEstimate {
  double low = 0, high = 0;
};

class Stage {
 public:
  virtual ~Stage() = default;
  [[nodiscard]] virtual std::string name() const = 0;
  /// Processes one mesh in place (its triangle primitives; other primitives
  /// pass through untouched).
  virtual StageReport run(Mesh& mesh, const StageContext& context) const = 0;
  /// True for stages whose output has new connectivity (the pipeline then keeps
  /// their input as the reference for later stages).
  [[nodiscard]] virtual bool changes_connectivity() const { return false; }
  /// True for stages that cannot run without StageContext::reference (e.g. fit
  /// without a target file): the pipeline refuses to start when no earlier
  /// stage changes the connectivity and PipelineOptions::reference is unset.
  [[nodiscard]] virtual bool needs_reference() const { return false; }
  /// The output's face count for an input of `faces` triangles, before any work
  /// (dry runs warn on large growth). Default: unchanged (same connectivity).
  [[nodiscard]] virtual FaceCountEstimate estimate_faces(FaceCountEstimate faces) const {
    return faces;
  }
};

struct StageInfo {
  std::string name;
  std::string summary;
  std::vector<OptionSpec> options;
  /// Builds the stage from validated options.
  std::function<std::unique_ptr<Stage>(const StageOptions&)> create;
};

class StageRegistry {
 public:
  /// A registry with every stage fairmesh ships.
  static StageRegistry builtin();

  /// Adds a stage; throws InvalidArgument if the name is taken or a default
  /// value does not satisfy its own spec.
  void add(StageInfo info);
  [[nodiscard]] const StageInfo* find(std::string_view name) const;
  [[nodiscard]] std::vector<std::string> names() const;
  [[nodiscard]] const std::vector<StageInfo>& stages() const { return stages_; }
  /// Checks `given` (unknown names, wrong types, out-of-range values) and fills
  /// in defaults. Throws InvalidArgument with one line listing what is accepted.
  /// Integers are accepted for number options; `context` prefixes messages.
  [[nodiscard]] StageOptions validate(std::string_view stage, const StageOptions& given,
                                      std::string_view context = {}) const;
  [[nodiscard]] std::unique_ptr<Stage> create(std::string_view stage,
                                              const StageOptions& given) const;

 private:
  std::vector<StageInfo> stages_;
};

struct PipelineStep {
  std::string stage;
  StageOptions options;  ///< validated, defaults filled in
};

struct PipelineSpec {
  std::vector<PipelineStep> steps;
};

/// Parses and validates a pipeline file's JSON: {"stages": [{"stage": NAME, OPTION: VALUE, ...},
/// ...]}. `source` names the file in error messages. Throws InvalidArgument.
PipelineSpec parse_pipeline(std::string_view json, const StageRegistry& registry,
                            std::string_view source);
/// Parses one inline step "NAME" or "NAME:opt=value,opt=value". Throws InvalidArgument.
PipelineStep parse_step(std::string_view text, const StageRegistry& registry);
/// The spec as pipeline-file JSON (defaults included), e.g. for --dry-run.
std::string to_json(const PipelineSpec& spec);

struct PipelineOptions {
  /// Threads in all (0 = all cores): up to this many meshes are processed
  /// concurrently, and a stage gets the threads left per mesh (a single mesh
  /// gets them all). 1 runs everything on one thread. Results do not depend on it.
  int threads = 0;
  /// Restrict work to these meshes (names or decimal indices); empty = all.
  std::vector<std::string> meshes;
  /// Log sink for progress lines (called under a lock).
  std::function<void(std::string_view)> log;
  /// Initial reference meshes (e.g. the original file before an external
  /// simplifier): mesh i of this scene is StageContext::reference for mesh i
  /// until a connectivity-changing stage replaces it. Null: no reference. Must
  /// have as many meshes as the processed scene (else InvalidArgument).
  const Scene* reference = nullptr;
};

struct MeshReport {
  int mesh = -1;
  std::string name;
  bool processed = false;  ///< false when filtered out or without triangle primitives
  std::vector<StageReport> stages;
};

struct PipelineReport {
  std::vector<MeshReport> meshes;
  double seconds = 0;
  int threads = 1;
  /// The scene's own warnings (Scene::warnings: what reading the input found,
  /// e.g. a material sampling a texture coordinate set its primitive lacks).
  std::vector<std::string> warnings;
  /// The report as JSON (stable structure, documented in docs/pipelines.md).
  [[nodiscard]] std::string to_json() const;
};

/// Checks what can be checked before any work: every stage can be created from
/// its options, and every stage that needs a reference surface gets one (from
/// options.reference or an earlier connectivity-changing stage). Throws
/// InvalidArgument naming the stage. run_pipeline() calls it first; --dry-run
/// calls it alone.
void check_pipeline(const PipelineSpec& spec, const StageRegistry& registry,
                    const PipelineOptions& options = {});

/// The stages of a checked pipeline, created once from their options. Creating a
/// stage may read files (fit's target=FILE is read and parsed then): check with
/// prepare_pipeline() before reading the input and run the result, or run one
/// prepared pipeline over many scenes, and each such file is read once.
struct PreparedPipeline {
  std::vector<std::shared_ptr<const Stage>> stages;  ///< in spec order
};

/// check_pipeline() that keeps the stages it created (same checks, same errors).
PreparedPipeline prepare_pipeline(const PipelineSpec& spec, const StageRegistry& registry,
                                  const PipelineOptions& options = {});

/// The output face count of the whole pipeline for an input of `faces`
/// triangles: every stage's Stage::estimate_faces in turn.
FaceCountEstimate estimate_faces(const PreparedPipeline& pipeline, std::size_t faces);

/// Runs `spec` over the scene's meshes. Throws the first stage error (naming the
/// mesh and stage) and leaves `scene` unchanged in that case; throws Cancelled
/// when progress.cancel is set.
PipelineReport run_pipeline(Scene& scene, const PipelineSpec& spec, const StageRegistry& registry,
                            const PipelineOptions& options = {}, const Progress& progress = {});

/// Runs prepared stages over the scene's meshes, as run_pipeline() over the spec
/// they were created from does, without creating them again. A stage that needs
/// a reference surface and gets none from `options` or an earlier stage is
/// refused as check_pipeline() refuses it (also when it was prepared with one).
/// The stages are only read (Stage::run is const), so one PreparedPipeline may
/// run several scenes, also concurrently.
PipelineReport run_pipeline(Scene& scene, const PreparedPipeline& pipeline,
                            const PipelineOptions& options = {}, const Progress& progress = {});

/// Accessors for validated options (throw InvalidArgument if missing or mistyped).
double option_number(const StageOptions& options, std::string_view name);
long long option_integer(const StageOptions& options, std::string_view name);
bool option_bool(const StageOptions& options, std::string_view name);
const std::string& option_string(const StageOptions& options, std::string_view name);

/// An option value as text, as `fairmesh stages` and the CLI's flag help print it: true, 0.7,
/// 1e-06 (six significant digits), 8, auto (a string as it is).
std::string option_value_text(const OptionValue& value);

}  // namespace fairmesh
