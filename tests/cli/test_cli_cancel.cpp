// Ctrl-C during a long pipeline run: the CLI stops at the next check, exits
// with 130, writes no output file (not even a temporary one) and leaves the
// input untouched.

#include <doctest/doctest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "fixtures.hpp"

extern char** environ;
namespace fs = std::filesystem;

#ifdef FAIRMESH_CLI
TEST_CASE("cli: Ctrl-C cancels a run with exit code 130 and no output file") {
  const fs::path dir =
      fs::path(FAIRMESH_TEST_TMP_DIR) / ("cli_cancel_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  // A mesh large enough that denoise + improve take seconds.
  const fixtures::VF s = fixtures::icosphere(7);
  const fairmesh::Positions V = fixtures::noisy(s.V, 0.002, 5);
  const fs::path in = dir / "big.off", out = dir / "out.off";
  {
    std::ofstream f(in);
    f.precision(17);
    f << "OFF\n" << V.rows() << ' ' << s.F.rows() << " 0\n";
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      f << V(v, 0) << ' ' << V(v, 1) << ' ' << V(v, 2) << '\n';
    for (Eigen::Index t = 0; t < s.F.rows(); ++t)
      f << "3 " << s.F(t, 0) << ' ' << s.F(t, 1) << ' ' << s.F(t, 2) << '\n';
  }
  const auto input_bytes = [&] {
    std::ifstream f(in, std::ios::binary);
    std::ostringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  const std::string before = input_bytes();

  const std::string exe = FAIRMESH_CLI;
  std::string a0 = exe, a1 = "run", a2 = "--stage", a3 = "denoise", a4 = "--stage", a5 = "improve",
              a6 = in.string(), a7 = out.string();
  char* argv[] = {a0.data(), a1.data(), a2.data(), a3.data(), a4.data(),
                  a5.data(), a6.data(), a7.data(), nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 2, (dir / "stderr.txt").c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  REQUIRE(posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv, environ) == 0);
  posix_spawn_file_actions_destroy(&actions);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  REQUIRE(::kill(pid, SIGINT) == 0);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 130);
  CHECK_FALSE(fs::exists(out));
  // no temporary file left beside the output either
  int others = 0;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename() != "big.off" && e.path().filename() != "stderr.txt") ++others;
  CHECK(others == 0);
  CHECK(input_bytes() == before);
}
#endif
