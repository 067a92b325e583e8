// fairmesh stages: list every registered stage with its options (for pipeline authors).

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "commands.hpp"
#include "fairmesh/pipeline/pipeline.hpp"

namespace fairmesh::cli {

namespace {
// Shortest readable form of a bound: 0, 0.5, 180, 1e+06 (never truncated digits).
std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
}  // namespace

namespace {

std::string value_text(const OptionValue& v) {
  return std::visit(
      [](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, bool>)
          return x ? "true" : "false";
        else if constexpr (std::is_same_v<T, std::string>)
          return x;
        else {
          std::ostringstream o;
          o << x;
          return o.str();
        }
      },
      v);
}

int list_stages() {
  const StageRegistry registry = StageRegistry::builtin();
  for (const auto& s : registry.stages()) {
    std::cout << s.name << ": " << s.summary << "\n";
    for (const auto& o : s.options) {
      std::ostringstream line;
      line << "    " << o.name << " = " << value_text(o.default_value);
      if (o.type == OptionType::choice) {
        line << "  (";
        for (std::size_t i = 0; i < o.choices.size(); ++i) line << (i ? "|" : "") << o.choices[i];
        line << ")";
      } else if (std::isfinite(o.min) || std::isfinite(o.max)) {
        line << "  (" << (std::isfinite(o.min) ? (o.min_exclusive ? "> " : ">= ") : "")
             << (std::isfinite(o.min) ? format_number(o.min) : "")
             << (std::isfinite(o.min) && std::isfinite(o.max) ? ", " : "")
             << (std::isfinite(o.max) ? "<= " : "")
             << (std::isfinite(o.max) ? format_number(o.max) : "") << ")";
      }
      std::cout << line.str() << "\n        " << o.help << "\n";
    }
  }
  if (registry.stages().empty()) std::cout << "(no stages registered)\n";
  return exit_ok;
}

}  // namespace

void add_stages_command(CLI::App& app, CommandContext& ctx) {
  auto* sub = app.add_subcommand("stages", "List the pipeline stages and their options");
  sub->callback([&ctx] { ctx.exit_code = guarded([] { return list_stages(); }); });
}

}  // namespace fairmesh::cli
