#pragma once
// Runs the fairmesh command-line tool (FAIRMESH_CLI, the built binary) as a user
// would, capturing its exit code, stdout and stderr. Only for tests compiled with
// FAIRMESH_CLI defined.

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "scene_fixtures.hpp"

namespace fixtures {

struct CliRun {
  int code = -1;  ///< exit code; -1 if the tool did not exit normally (a crash)
  std::string out, err;
};

inline std::string quote(const std::filesystem::path& p) {
  return "'" + p.string() + "'";
}

/// `fairmesh ARGS` with stdin from /dev/null.
inline CliRun run_cli(const std::string& args) {
  static int counter = 0;
  const std::filesystem::path dir = std::filesystem::path(FAIRMESH_TEST_TMP_DIR) / "cli_runs";
  std::filesystem::create_directories(dir);
  // CTest runs test cases as parallel processes: names must not collide
  const std::string id = "r" + std::to_string(::getpid()) + "_" + std::to_string(counter++);
  const std::filesystem::path out = dir / ("out" + id + ".txt");
  const std::filesystem::path err = dir / ("err" + id + ".txt");
  const std::string cmd = std::string("'") + FAIRMESH_CLI + "' " + args + " >" + quote(out) +
                          " 2>" + quote(err) + " </dev/null";
  const int rc = std::system(cmd.c_str());
  CliRun r;
  r.code = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = read_text(out);
  r.err = read_text(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

}  // namespace fixtures
