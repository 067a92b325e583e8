// fairmesh command-line tool: global flags, subcommand registration, exit codes.
// Each subcommand lives in its own cmd_*.cpp.

#include <CLI/CLI.hpp>
#include <iostream>

#include "blas_threads.hpp"
#include "commands.hpp"
#include "fairmesh/core/version.hpp"
#include "huge_pages.hpp"

namespace {

constexpr const char* exit_codes_help =
    "\nExit codes: 0 success, 1 usage error, 2 input error, 3 processing error,\n"
    "4 output error, 130 cancelled (Ctrl-C).";

}  // namespace

int main(int argc, char** argv) {
  fairmesh::tools::single_blas_thread();  // before tune_malloc re-executes
  fairmesh::tools::tune_malloc(argv);
  using namespace fairmesh::cli;
  CLI::App app{"fairmesh: non-iterative global mesh optimization for glTF and mesh files"};
  app.footer(exit_codes_help);
  app.require_subcommand(0, 1);
  app.fallthrough();
  CommandContext ctx;
  bool show_version = false;
  app.add_flag("--version", show_version, "Print the version and exit");
  app.add_flag("-q,--quiet", ctx.flags.quiet, "No progress or log output");

  // Subcommands (one line each, in the order they appear in --help).
  add_info_command(app, ctx);
  add_convert_command(app, ctx);
  add_noise_command(app, ctx);
  add_compare_command(app, ctx);
  add_run_command(app, ctx);
  add_stages_command(app, ctx);
  add_subdivide_command(app, ctx);
  add_fit_command(app, ctx);
  add_simplify_command(app, ctx);
  add_improve_command(app, ctx);
  add_denoise_command(app, ctx);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "fairmesh: usage error: " << e.what() << "\n";
    std::cerr << "Run 'fairmesh --help' for usage.\n";
    return exit_usage;
  }
  if (show_version) {
    std::cout << "fairmesh " << fairmesh::version_string << " (" << fairmesh::dependency_versions()
              << ")\n";
    return exit_ok;
  }
  if (app.get_subcommands().empty()) {
    std::cout << app.help();
    return exit_usage;
  }
  return ctx.exit_code;
}
