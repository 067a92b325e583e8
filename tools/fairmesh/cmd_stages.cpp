// fairmesh stages: list every registered stage with its options (for pipeline authors).

#include <CLI/CLI.hpp>
#include <iostream>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "stage_flags.hpp"

namespace fairmesh::cli {

namespace {

int list_stages() {
  const StageRegistry registry = StageRegistry::builtin();
  for (const auto& s : registry.stages()) {
    std::cout << s.name << ": " << s.summary << "\n";
    for (const auto& o : s.options) {
      std::ostringstream line;
      line << "    " << o.name << " = " << option_value_text(o.default_value);
      if (o.type == OptionType::choice) {
        line << "  (";
        for (std::size_t i = 0; i < o.choices.size(); ++i) line << (i ? "|" : "") << o.choices[i];
        line << ")";
      } else if (const std::string range = option_range_text(o); !range.empty()) {
        line << "  (" << range << ")";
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
