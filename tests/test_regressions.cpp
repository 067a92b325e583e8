// Replays every input in tests/data/regressions/TARGET/ through the fuzz target
// body of that name (tests/fuzz/fuzz_targets.hpp): each must be refused with a
// clean fairmesh error or read, welded, written and read back. A crash, a
// sanitizer report (scripts/test.sh --asan) or any other exception fails.

#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "fuzz/fuzz_targets.hpp"

namespace fs = std::filesystem;

TEST_CASE("every fuzzer regression input gives a clean error or a readable result") {
  const fs::path root = fs::path(FAIRMESH_TEST_DATA_DIR) / "regressions";
  fairmesh::fuzz::set_work_dir(fs::path(FAIRMESH_TEST_TMP_DIR) / "regressions");
  std::size_t replayed = 0;
  for (const char* target : {"gltf", "obj", "ply", "off", "stl", "pipeline"}) {
    const fs::path dir = root / target;
    if (!fs::is_directory(dir)) continue;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file() && e.path().filename() != "README.md") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      std::ifstream in(f, std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      CAPTURE(f.string());
      CHECK_NOTHROW(fairmesh::fuzz::run_target(
          target, reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
      ++replayed;
    }
  }
  MESSAGE(replayed, " regression inputs replayed");
  CHECK(replayed > 0);
}

TEST_CASE("the fuzz target bodies accept the seeds and refuse garbage") {
  fairmesh::fuzz::set_work_dir(fs::path(FAIRMESH_TEST_TMP_DIR) / "regressions");
  const fs::path seeds = fs::path(FAIRMESH_TEST_DATA_DIR).parent_path() / "fuzz" / "seeds";
  using fairmesh::fuzz::Outcome;
  std::size_t accepted = 0;
  for (const char* target : {"gltf", "obj", "ply", "off", "stl", "pipeline"}) {
    for (const auto& e : fs::directory_iterator(seeds / target)) {
      if (e.path().extension() == ".txt") continue;  // inline-step seeds are not pipeline files
      std::ifstream in(e.path(), std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      CAPTURE(e.path().string());
      CHECK(fairmesh::fuzz::run_target(target, reinterpret_cast<const std::uint8_t*>(bytes.data()),
                                       bytes.size()) == Outcome::accepted);
      ++accepted;
    }
    const std::string garbage = "\x01\x02 not a mesh \xff";
    CHECK(fairmesh::fuzz::run_target(target, reinterpret_cast<const std::uint8_t*>(garbage.data()),
                                     garbage.size()) == Outcome::rejected);
  }
  CHECK(accepted >= 15);
}
