#pragma once
// Private: the StageInfo of each built-in stage, defined next to its adapter and
// registered in StageRegistry::builtin() (stages_builtin.cpp), plus small
// helpers for declaring options.

#include <string>
#include <utility>
#include <vector>

#include "fairmesh/pipeline/pipeline.hpp"

namespace fairmesh::detail {

/// "simplify" and "improve" (stages_simplify_improve.cpp).
StageInfo simplify_stage_info();
StageInfo improve_stage_info();

/// "subdivide": OpenSubdiv refinement (limit / refined) or the global
/// least-squares modes on subdivision connectivity (stage_subdivide.cpp).
StageInfo subdivide_stage_info();

/// "fit": moves the mesh's vertices, as a subdivision cage, so that its
/// subdivision surface fits a target surface (stage_fit.cpp).
StageInfo fit_stage_info();

inline OptionSpec choice_option(std::string name, std::string help, std::string def,
                                std::vector<std::string> choices) {
  OptionSpec s;
  s.name = std::move(name);
  s.type = OptionType::choice;
  s.help = std::move(help);
  s.default_value = std::move(def);
  s.choices = std::move(choices);
  return s;
}

inline OptionSpec number_option(std::string name, std::string help, double def, double min,
                                double max, bool min_exclusive = false) {
  OptionSpec s;
  s.name = std::move(name);
  s.type = OptionType::number;
  s.help = std::move(help);
  s.default_value = def;
  s.min = min;
  s.max = max;
  s.min_exclusive = min_exclusive;
  return s;
}

inline OptionSpec integer_option(std::string name, std::string help, long long def, double min,
                                 double max) {
  OptionSpec s;
  s.name = std::move(name);
  s.type = OptionType::integer;
  s.help = std::move(help);
  s.default_value = def;
  s.min = min;
  s.max = max;
  return s;
}

inline OptionSpec bool_option(std::string name, std::string help, bool def) {
  OptionSpec s;
  s.name = std::move(name);
  s.type = OptionType::boolean;
  s.help = std::move(help);
  s.default_value = def;
  return s;
}

inline OptionSpec text_option(std::string name, std::string help, std::string def) {
  OptionSpec s;
  s.name = std::move(name);
  s.type = OptionType::text;
  s.help = std::move(help);
  s.default_value = std::move(def);
  return s;
}

}  // namespace fairmesh::detail
