#include "stage_flags.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <variant>

#include "fairmesh/core/error.hpp"

namespace fairmesh::cli {

namespace {

// Shortest readable form of a bound: 0, 0.5, 180, 1e+06 (never truncated digits).
std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string capitalised(std::string text) {
  if (!text.empty()) text[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(text[0])));
  return text;
}

// "Spec help (one of a, b; default a; >= 0, <= 1)".
std::string help_text(const OptionSpec& s) {
  std::string detail;
  if (s.type == OptionType::choice) {
    for (std::size_t i = 0; i < s.choices.size(); ++i)
      detail += (i ? ", " : "one of ") + s.choices[i];
    detail += "; ";
  }
  const std::string def = option_value_text(s.default_value);
  detail += "default " + (def.empty() ? std::string("empty") : def);
  if (const std::string range = option_range_text(s); !range.empty()) detail += "; " + range;
  return capitalised(s.help) + " (" + detail + ")";
}

// The long name among CLI11 names "-l,--levels".
std::string long_name(const std::string& names) {
  const auto comma = names.rfind(',');
  return comma == std::string::npos ? names : names.substr(comma + 1);
}

}  // namespace

std::string flag_name(const std::string& option) {
  std::string f = "--" + option;
  std::replace(f.begin(), f.end(), '_', '-');
  return f;
}

std::string option_range_text(const OptionSpec& s) {
  const bool lo = std::isfinite(s.min), hi = std::isfinite(s.max);
  std::string r;
  if (lo) r += (s.min_exclusive ? "> " : ">= ") + format_number(s.min);
  if (lo && hi) r += ", ";
  if (hi) r += "<= " + format_number(s.max);
  return r;
}

const std::vector<OptionSpec>& stage_specs(const std::string& stage) {
  static const StageRegistry registry = StageRegistry::builtin();
  const StageInfo* info = registry.find(stage);
  if (!info) throw InvalidArgument("unknown stage '" + stage + "'");
  return info->options;
}

StageFlags::Slot& StageFlags::add_slot(CLI::App* sub, const std::string& names,
                                       const std::string& option, OptionType type,
                                       const std::string& help) {
  Slot& s = slots_.emplace_back();
  s.option = option;
  s.flag = long_name(names);
  s.type = type;
  if (type == OptionType::number)
    s.cli = sub->add_option(names, s.number, help);
  else if (type == OptionType::integer)
    s.cli = sub->add_option(names, s.integer, help);
  else
    s.cli = sub->add_option(names, s.text, help);
  return s;
}

StageFlags::Slot& StageFlags::add_fixed(CLI::App* sub, const std::string& names,
                                        const std::string& option, OptionValue value,
                                        const std::string& help) {
  Slot& s = slots_.emplace_back();
  s.option = option;
  s.flag = long_name(names);
  s.has_fixed = true;
  s.fixed = std::move(value);
  s.cli = sub->add_flag(names, help);
  return s;
}

void StageFlags::alias_flag(CLI::App* sub, const std::string& flag, const std::string& option,
                            OptionValue value, const std::string& help) {
  add_fixed(sub, flag, option, std::move(value), help);
}

void StageFlags::alias_option(CLI::App* sub, const std::string& flag, const std::string& option,
                              OptionType type, const std::string& help) {
  add_slot(sub, flag, option, type, help);
}

StageOptions StageFlags::given() const {
  StageOptions out;
  std::map<std::string, std::string> by;  // option -> the flag that gave it
  for (const Slot& s : slots_) {
    if (s.cli->count() == 0) continue;
    const OptionValue v = s.has_fixed                     ? s.fixed
                          : s.type == OptionType::number  ? OptionValue(s.number)
                          : s.type == OptionType::integer ? OptionValue(s.integer)
                                                          : OptionValue(s.text);
    if (const auto it = by.find(s.option); it != by.end()) {
      if (out.at(s.option) != v)
        throw InvalidArgument("give only one of " + it->second + " and " + s.flag);
      continue;
    }
    by[s.option] = s.flag;
    out[s.option] = v;
  }
  return out;
}

void add_stage_flags(CLI::App* sub, const std::vector<OptionSpec>& specs, StageFlags& storage,
                     const FlagRules& rules) {
  for (const OptionSpec& s : specs) {
    if (rules.skip.count(s.name)) continue;
    std::string names = flag_name(s.name);
    if (const auto it = rules.short_names.find(s.name); it != rules.short_names.end())
      names = it->second + "," + names;
    if (s.type != OptionType::boolean) {
      storage.add_slot(sub, names, s.name, s.type, help_text(s));
      continue;
    }
    // on by default: --no-NAME turns it off; off by default: --NAME turns it on
    const bool on = std::get<bool>(s.default_value);
    const std::string flag = flag_name(s.name);
    storage.add_fixed(sub, on ? "--no-" + flag.substr(2) : flag, s.name, !on,
                      (on ? "Turn off (on by default): " : "Turn on (off by default): ") + s.help);
  }
}

void add_improve_flags(CLI::App* sub, StageFlags& storage, const FlagRules& rules) {
  add_stage_flags(sub, stage_specs("improve"), storage, rules);
  storage.alias_flag(sub, "--no-slide", "slide_curves", false,
                     "Pin crease, seam and border vertices instead of sliding them (the same as "
                     "--no-slide-curves)");
}

}  // namespace fairmesh::cli
