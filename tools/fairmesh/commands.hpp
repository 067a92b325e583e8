#pragma once
// Registration of the CLI's subcommands. Each cmd_*.cpp defines one add_*_command
// that declares its options on a CLI11 subcommand and sets ctx.exit_code when it
// runs.

#include "common.hpp"

namespace CLI {
class App;
}

namespace fairmesh::cli {

struct CommandContext {
  GlobalFlags flags;
  int exit_code = exit_ok;
};

/// fairmesh info (cmd_info.cpp)
void add_info_command(CLI::App& app, CommandContext& ctx);
/// fairmesh convert (cmd_convert.cpp)
void add_convert_command(CLI::App& app, CommandContext& ctx);
/// fairmesh compare (cmd_compare.cpp)
void add_compare_command(CLI::App& app, CommandContext& ctx);
/// fairmesh noise (cmd_noise.cpp)
void add_noise_command(CLI::App& app, CommandContext& ctx);
void add_run_command(CLI::App& app, CommandContext& ctx);
void add_simplify_command(CLI::App& app, CommandContext& ctx);
void add_improve_command(CLI::App& app, CommandContext& ctx);
void add_stages_command(CLI::App& app, CommandContext& ctx);
/// fairmesh denoise (cmd_denoise.cpp)
void add_denoise_command(CLI::App& app, CommandContext& ctx);
/// fairmesh subdivide (cmd_subdivide.cpp)
void add_subdivide_command(CLI::App& app, CommandContext& ctx);
/// fairmesh fit (cmd_fit.cpp)
void add_fit_command(CLI::App& app, CommandContext& ctx);

}  // namespace fairmesh::cli
