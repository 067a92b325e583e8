// Command-line parsing of fairmesh-mpi (options.hpp).

#include "options.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <sstream>

#include "fairmesh/algorithms/denoise.hpp"
#include "fairmesh/core/error.hpp"

namespace fairmesh::mpi {

namespace {

/// Denoise options whose steps run after the global solve: fairmesh-mpi's
/// value for each (the plain solve), and whether a given value keeps the step
/// off.
struct PlainOption {
  const char* name;
  OptionValue plain;
  bool (*keeps_off)(const OptionValue&);
};

bool is_false(const OptionValue& v) {
  return !std::get<bool>(v);
}
bool is_zero(const OptionValue& v) {
  return std::get<double>(v) == 0.0;
}
bool is_off(const OptionValue& v) {
  return std::get<std::string>(v) == "off";
}
bool any_value(const OptionValue&) {
  return true;
}

const std::vector<PlainOption>& plain_options() {
  static const std::vector<PlainOption> list = {
      {"normal_guided", std::string("off"), is_off},
      {"preserve_volume", false, is_false},
      {"noise_budget", 0.0, is_zero},
      {"normal_displacement", false, is_false},
      {"fold_guard", false, is_false},
      {"tangential_limit", 0.0, any_value},
      {"normal_guided_iterations", 10LL, any_value},
  };  // one per line
  return list;
}

/// The options of `fair` (no stage of its own: declared here, once).
std::vector<OptionSpec> fair_specs() {
  const StageRegistry registry = StageRegistry::builtin();
  const StageInfo* d = registry.find("denoise");
  std::vector<OptionSpec> specs;
  for (const auto& s : d->options)
    if (s.name == "weights" || s.name == "boundary") specs.push_back(s);
  specs.push_back({.name = "lambda",
                   .type = OptionType::number,
                   .help = "face barycenter weight (smaller = smoother)",
                   .default_value = 0.5,
                   .min = 0.0,
                   .max = 1e6});
  specs.push_back({.name = "mu",
                   .type = OptionType::number,
                   .help = "positional weight of every vertex (0 = none)",
                   .default_value = 0.0,
                   .min = 0.0,
                   .max = 1e6});
  specs.push_back({.name = "ring",
                   .type = OptionType::number,
                   .help = "one-ring barycenter weight of every vertex (0 = none)",
                   .default_value = 0.0,
                   .min = 0.0,
                   .max = 1e6});
  return specs;
}

std::vector<OptionSpec> denoise_specs() {
  return StageRegistry::builtin().find("denoise")->options;
}

std::string dashed(std::string name) {
  std::replace(name.begin(), name.end(), '_', '-');
  return name;
}

double parse_number(const std::string& flag, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v))
    throw InvalidArgument(flag + ": '" + text + "' is not a number");
  return v;
}

/// Parses one stage flag at args[i] (advancing i past its value) into `given`.
/// Returns false when args[i] is no flag of `specs`.
bool parse_stage_flag(const std::vector<OptionSpec>& specs, const std::vector<std::string>& args,
                      std::size_t& i, StageOptions& given) {
  const std::string& a = args[i];
  for (const auto& s : specs) {
    const std::string flag = "--" + dashed(s.name);
    if (s.type == OptionType::boolean) {
      if (a == flag || a == "--no-" + dashed(s.name)) {
        given[s.name] = a == flag;
        return true;
      }
      continue;
    }
    if (a != flag) continue;
    if (i + 1 >= args.size()) throw InvalidArgument(flag + " needs a value");
    const std::string& v = args[++i];
    if (s.type == OptionType::number) given[s.name] = parse_number(flag, v);
    if (s.type == OptionType::integer) {
      const double x = parse_number(flag, v);
      if (x != std::floor(x)) throw InvalidArgument(flag + ": '" + v + "' is not an integer");
      given[s.name] = static_cast<long long>(x);
    }
    if (s.type == OptionType::choice || s.type == OptionType::text) given[s.name] = v;
    return true;
  }
  return false;
}

/// Parses a solver or tool flag at args[i]; false when it is none.
bool parse_tool_flag(const std::vector<std::string>& args, std::size_t& i, Command& c) {
  const std::string& a = args[i];
  auto value = [&]() -> const std::string& {
    if (i + 1 >= args.size()) throw InvalidArgument(a + " needs a value");
    return args[++i];
  };
  if (a == "-q" || a == "--quiet") {
    c.quiet = true;
  } else if (a == "--pc") {
    const std::string& v = value();
    if (v != "jacobi" && v != "gamg")
      throw InvalidArgument("--pc: '" + v + "' is not one of jacobi, gamg");
    c.solve.pc = v == "gamg" ? Preconditioner::gamg : Preconditioner::jacobi;
  } else if (a == "--root-read") {
    c.root_read = true;
  } else if (a == "--matrix-free") {
    c.solve.matrix_free = true;
  } else if (a == "--rtol") {
    c.solve.rtol = parse_number(a, value());
    if (!(c.solve.rtol > 0.0 && c.solve.rtol < 1.0)) throw InvalidArgument("--rtol: not in (0, 1)");
  } else if (a == "--max-iterations" || a == "--fixed-iterations") {
    const double x = parse_number(a, value());
    if (!(x >= 0 && x <= 1e9 && x == std::floor(x)))
      throw InvalidArgument(a + ": not a non-negative integer");
    (a == "--max-iterations" ? c.solve.max_iterations : c.solve.fixed_iterations) =
        static_cast<int>(x);
  } else if (a == "--partitioner") {
    c.solve.partitioner = value();
  } else if (a == "--report") {
    c.report = value();
  } else {
    return false;
  }
  return true;
}

/// The denoise stage's options, validated, with the plain-solve values of the
/// post-solve steps (refusing a value that turns one on).
StageOptions denoise_options(StageOptions given) {
  for (const auto& p : plain_options()) {
    auto it = given.find(p.name);
    if (it == given.end()) {
      given[p.name] = p.plain;
    } else if (!p.keeps_off(it->second)) {
      throw InvalidArgument("--" + dashed(p.name) + " " + option_value_text(it->second) +
                            ": not reproduced by the distributed path, which solves the "
                            "plain global problem (see docs/scale-out.md)");
    }
  }
  return StageRegistry::builtin().validate("denoise", given, "fairmesh-mpi denoise");
}

LaplacianWeights weights_from(const std::string& s) {
  static const std::map<std::string, LaplacianWeights> m = {
      {"uniform", LaplacianWeights::uniform},
      {"cotangent", LaplacianWeights::cotangent},
      {"inverse_distance", LaplacianWeights::inverse_distance},
      {"mean_value", LaplacianWeights::mean_value}};
  return m.at(s);  // validated against the stage's choices
}

BoundaryMode boundary_from(const std::string& s) {
  return s == "fixed" ? BoundaryMode::fixed
                      : (s == "free" ? BoundaryMode::free : BoundaryMode::smooth);
}

ProblemSettings denoise_settings(const StageOptions& o) {
  ProblemSettings p;
  p.verb = Verb::denoise;
  const double lambda = option_number(o, "lambda");
  p.strength = option_number(o, "strength");
  p.lambda_given = lambda > 0;
  p.lambda = lambda > 0 ? lambda : lambda_for_strength(p.strength);
  p.adaptive_lambda = option_bool(o, "adaptive_lambda");
  p.mu = option_number(o, "mu");
  p.crease_edge_weight = option_number(o, "crease_weight");
  p.detect_features = option_string(o, "features") == "auto";
  p.feature_detection.feature_angle = option_number(o, "feature_angle");
  p.boundary = boundary_from(option_string(o, "boundary"));
  p.weights = weights_from(option_string(o, "weights"));
  p.pin_corners = option_bool(o, "pin_corners");
  return p;
}

ProblemSettings fair_settings(const StageOptions& given) {
  StageOptions o;
  for (const auto& s : fair_specs()) {
    auto it = given.find(s.name);
    o[s.name] = it == given.end() ? s.default_value : it->second;
    if (s.type == OptionType::number) {
      const double v = std::get<double>(o[s.name]);
      if (v < s.min || v > s.max)
        throw InvalidArgument("--" + dashed(s.name) + ": " + option_value_text(o[s.name]) +
                              " is out of range [" + option_value_text(s.min) + ", " +
                              option_value_text(s.max) + "]");
    }
  }
  ProblemSettings p;
  p.verb = Verb::fair;
  p.lambda = option_number(o, "lambda");
  p.mu = option_number(o, "mu");
  p.ring_weight = option_number(o, "ring");
  p.boundary = boundary_from(option_string(o, "boundary"));
  p.weights = weights_from(option_string(o, "weights"));
  p.detect_features = false;
  if (p.lambda == 0 && p.mu == 0 && p.ring_weight == 0 && p.boundary != BoundaryMode::fixed)
    throw InvalidArgument("fair: no constraint row (give --lambda, --mu or --ring > 0)");
  return p;
}

void parse_grid(const std::string& in, Command& c) {
  int r = 0, k = 0;
  char x = 0;
  std::istringstream s(in.substr(5));
  if (!(s >> r >> x >> k) || x != 'x' || r < 2 || k < 2 || !s.eof() ||
      static_cast<double>(r) * k > 1e9)
    throw InvalidArgument(in + ": expected grid:ROWSxCOLS with at least 2 of each");
  c.grid_rows = r;
  c.grid_cols = k;
}

/// One help entry per option of `specs` (the post-solve options left out).
void list_specs(std::ostringstream& o, const std::vector<OptionSpec>& specs) {
  for (const auto& s : specs) {
    const bool plain = std::any_of(plain_options().begin(), plain_options().end(),
                                   [&s](const PlainOption& p) { return s.name == p.name; });
    if (plain) continue;
    std::string flag = "--" + dashed(s.name);
    if (s.type == OptionType::boolean) flag = "--[no-]" + dashed(s.name);
    if (s.type == OptionType::choice) {
      std::string c;
      for (const auto& x : s.choices) c += (c.empty() ? "" : "|") + x;
      flag += " " + c;
    } else if (s.type != OptionType::boolean) {
      flag += " X";
    }
    o << "  " << flag << "\n      " << s.help << " (default " << option_value_text(s.default_value)
      << ")\n";
  }
}

}  // namespace

Command parse_command(const std::vector<std::string>& args) {
  if (args.empty()) throw InvalidArgument("missing command (denoise or fair); see --help");
  Command c;
  if (args[0] != "denoise" && args[0] != "fair")
    throw InvalidArgument("unknown command '" + args[0] + "' (denoise or fair)");
  const bool denoise = args[0] == "denoise";
  const std::vector<OptionSpec> specs = denoise ? denoise_specs() : fair_specs();
  StageOptions given;
  std::vector<std::string> positional;
  for (std::size_t i = 1; i < args.size(); ++i) {
    if (parse_stage_flag(specs, args, i, given) || parse_tool_flag(args, i, c)) continue;
    if (args[i].size() > 1 && args[i][0] == '-')
      throw InvalidArgument("unknown option '" + args[i] + "' (see fairmesh-mpi --help)");
    positional.push_back(args[i]);
  }
  if (positional.size() != 2)
    throw InvalidArgument(args[0] + ": expected IN OUT, got " + std::to_string(positional.size()) +
                          " file arguments");
  c.input = positional[0];
  c.output = positional[1];
  if (c.input.rfind("grid:", 0) == 0) parse_grid(c.input, c);
  c.problem = denoise ? denoise_settings(denoise_options(given)) : fair_settings(given);
  if (c.solve.matrix_free && c.solve.pc == Preconditioner::gamg)
    throw InvalidArgument("--matrix-free: GAMG needs the assembled A^T A (use --pc jacobi)");
  return c;
}

std::string usage() {
  std::ostringstream o;
  o << "fairmesh-mpi: the global solve of fairmesh distributed over MPI ranks (PETSc)\n\n"
       "  mpirun -np N fairmesh-mpi denoise IN OUT [options]\n"
       "  mpirun -np N fairmesh-mpi fair IN OUT [options]\n\n"
       "IN: PLY/OBJ/OFF/STL/glTF (read by rank 0; binary triangle PLY: each rank reads its\n"
       "byte range), or grid:ROWSxCOLS (generated). OUT: written by rank 0 (temporary file +\n"
       "rename), or - for none.\n\n"
       "denoise options (the denoise stage's; the steps after the solve stay off):\n";
  list_specs(o, denoise_specs());
  o << "\nfair options (Laplacian + face, vertex and one-ring rows; METHOD.md §2):\n";
  list_specs(o, fair_specs());
  o << "\nsolver:\n"
       "  --pc jacobi|gamg       CG preconditioner (default jacobi)\n"
       "  --matrix-free          A^T A applied as A^T (A p) (MATSHELL), not assembled\n"
       "  --rtol X               CG: residual reduction (default 1e-10)\n"
       "  --max-iterations N     CG iteration limit (default 20000)\n"
       "  --fixed-iterations N   benchmarks: exactly N CG iterations per coordinate\n"
       "  --partitioner NAME     ptscotch (default when available) or current\n"
       "  --report FILE          JSON report of sizes, ghosts, iterations, time, memory\n"
       "  --root-read            binary PLY too: rank 0 reads the whole file\n"
       "  -q, --quiet            no log output\n\n"
       "Exit codes: 0 ok, 1 usage, 2 input error, 3 processing error, 4 output error.\n";
  return o.str();
}

}  // namespace fairmesh::mpi
