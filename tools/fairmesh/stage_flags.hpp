#pragma once
// The flags of the stage subcommands, derived from the stage's OptionSpecs (the registry's,
// which come from the stage's option table): one --name-with-dashes per option, its help the
// spec's help plus the default and the range or choices; booleans as --name when off by
// default and --no-name when on. Only what the user passes reaches the stage (the registry
// fills in the rest), so a subcommand's defaults are the stage's. Hand-written aliases (e.g.
// denoise --free-corners) set an option too; one option given two different values by two flags
// is a usage error.

#include <deque>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "fairmesh/pipeline/pipeline.hpp"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace fairmesh::cli {

/// What add_stage_flags() leaves out or spells differently.
struct FlagRules {
  /// Options without a derived flag (the command sets them itself or by an alias).
  std::set<std::string> skip;
  /// Extra short names, e.g. {"levels", "-l"}.
  std::map<std::string, std::string> short_names;
};

/// The storage of a command's stage flags (CLI11 keeps pointers into it: neither copied nor
/// moved once flags are added).
class StageFlags {
 public:
  StageFlags() = default;
  StageFlags(const StageFlags&) = delete;
  StageFlags& operator=(const StageFlags&) = delete;

  /// An alias flag without a value: `flag` sets `option` to `value`.
  void alias_flag(CLI::App* sub, const std::string& flag, const std::string& option,
                  OptionValue value, const std::string& help);
  /// An alias taking a value of the option's type (`type`).
  void alias_option(CLI::App* sub, const std::string& flag, const std::string& option,
                    OptionType type, const std::string& help);

  /// The options the user gave (only those). Throws InvalidArgument when two flags gave one
  /// option different values ("give only one of --x and --y").
  [[nodiscard]] StageOptions given() const;

 private:
  friend void add_stage_flags(CLI::App*, const std::vector<OptionSpec>&, StageFlags&,
                              const FlagRules&);
  struct Slot {
    std::string option, flag;
    OptionType type = OptionType::number;
    bool has_fixed = false;  ///< a flag without a value: sets `fixed`
    OptionValue fixed;
    double number = 0;
    long long integer = 0;
    std::string text;
    CLI::Option* cli = nullptr;
  };
  Slot& add_slot(CLI::App* sub, const std::string& names, const std::string& option,
                 OptionType type, const std::string& help);
  Slot& add_fixed(CLI::App* sub, const std::string& names, const std::string& option,
                  OptionValue value, const std::string& help);
  std::deque<Slot> slots_;  // stable addresses
};

/// Adds one flag per option of `specs` (not in rules.skip) to `sub`, stored in `storage`.
void add_stage_flags(CLI::App* sub, const std::vector<OptionSpec>& specs, StageFlags& storage,
                     const FlagRules& rules = {});

/// The improve stage's flags, shared by `improve` and `simplify --improve`: add_stage_flags()
/// plus the alias --no-slide (slide_curves off).
void add_improve_flags(CLI::App* sub, StageFlags& storage, const FlagRules& rules = {});

/// The OptionSpecs of a built-in stage.
const std::vector<OptionSpec>& stage_specs(const std::string& stage);

/// "--name-with-dashes" of an option name.
std::string flag_name(const std::string& option);

/// The range of a number or integer option, e.g. ">= 0, <= 1" or "> 0" ("" when unbounded).
std::string option_range_text(const OptionSpec& spec);

}  // namespace fairmesh::cli
