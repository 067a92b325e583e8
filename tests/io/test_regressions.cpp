// The bad-input corpus (tests/data/regressions/, written by
// scripts/make_regressions.py plus inputs found by fuzzing):
//  - every listed file through the library loader and the CLI (`info`,
//    `convert`, `run --stage S` for every registered stage), asserting the
//    documented exit code, one error line naming the file and the problem, no
//    output file (nor a temporary one) left behind, and the input unchanged;
//  - every file of the corpus replayed through the fuzz target bodies
//    (tests/fuzz/fuzz_targets.hpp): a clean fairmesh error or a scene that is
//    welded, written in every format and read back.
// Run under the asan preset to catch memory errors and undefined behaviour.

#include <doctest/doctest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fuzz/fuzz_targets.hpp"
#include "fuzz/mutate.hpp"

#ifdef FAIRMESH_CLI
#include "cli_run.hpp"
#include "scene_fixtures.hpp"
#endif

namespace fs = std::filesystem;
using namespace fairmesh;

namespace {

const fs::path& corpus() {
  static const fs::path root = fs::path(FAIRMESH_TEST_DATA_DIR) / "regressions";
  return root;
}

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// FNV-1a 64 of the file's bytes plus its size and modification time: "unchanged".
struct Fingerprint {
  std::uint64_t hash = 1469598103934665603ull;
  std::uintmax_t size = 0;
  fs::file_time_type mtime;
  bool operator==(const Fingerprint&) const = default;
};

Fingerprint fingerprint(const fs::path& p) {
  Fingerprint f;
  for (const unsigned char c : bytes_of(p)) f.hash = (f.hash ^ c) * 1099511628211ull;
  f.size = fs::file_size(p);
  f.mtime = fs::last_write_time(p);
  return f;
}

/// A broken input: the loader throws InputError (CLI exit code 2) with a
/// message containing every fragment.
struct BadCase {
  const char* file;  ///< under tests/data/regressions
  std::vector<const char*> message;
};

// clang-format off
const std::vector<BadCase> bad_cases = {
    // glTF / GLB
    {"gltf/empty.glb", {"empty"}},
    {"gltf/empty.gltf", {"empty"}},
    {"gltf/truncated.glb", {"truncated GLB", "declares 656 bytes but the file has 437"}},
    {"gltf/truncated_header.glb", {"truncated GLB", "header alone needs 12"}},
    {"gltf/glb_chunk_length_past_end.glb", {"GLB chunk 0", "declares 2147483632 bytes"}},
    {"gltf/glb_total_length_wrong.glb", {"header declares 756 bytes but the file has 656"}},
    {"gltf/glb_version_3.glb", {"container version 3"}},
    {"gltf/glb_bitflip_json.glb", {"invalid JSON", "column 21"}},
    {"gltf/glb_bin_chunk_short.glb", {"GLB chunk", "remain"}},
    {"gltf/bad_json.gltf", {"invalid JSON", "line 1"}},
    {"gltf/number_overflow.gltf", {"invalid JSON", "number overflow", "1e999"}},
    {"gltf/not_an_object.gltf", {"root is an array"}},
    {"gltf/accessor_past_bufferview.gltf", {"/accessors/0", "needs 480 bytes", "has only 48"}},
    {"gltf/accessor_offset_past_bufferview.gltf", {"/accessors/0", "byteOffset 44", "has only 48"}},
    {"gltf/bufferview_past_buffer.gltf", {"/bufferViews/1", "exceeds the 72 bytes of buffer 0"}},
    {"gltf/huge_count_without_bufferview.gltf", {"/accessors/2/count", "exceeds the limit"}},
    {"gltf/count_above_2p53.gltf", {"/accessors/0/count", "out of range (above 2^53)"}},
    {"gltf/huge_count.gltf", {"/accessors/0/count", "exceeds the limit"}},
    {"gltf/wrong_type_count.gltf", {"/accessors/0/count", "expected an integer"}},
    {"gltf/accessor_index_out_of_range.gltf", {"POSITION", "invalid index 7 into accessors"}},
    {"gltf/index_out_of_range.gltf", {"/indices", "index 9", "out of range", "4 vertices"}},
    {"gltf/missing_bin.gltf", {"/buffers/0/uri", "tetra_missing.bin", "not found"}},
    {"gltf/data_uri_bad_base64.gltf", {"/buffers/0/uri", "cannot decode the data URI"}},
    {"gltf/data_uri_too_short.gltf", {"/buffers/0/uri", "byteLength 72"}},
    {"gltf/data_uri_not_base64.gltf", {"/buffers/0/uri", "cannot decode the data URI"}},
    {"gltf/data_uri_empty.gltf", {"/buffers/0/uri", "cannot decode the data URI"}},
    {"gltf/nan_position.gltf", {"POSITION", "non-finite value (nan) at vertex 1"}},
    {"gltf/inf_position.gltf", {"POSITION", "non-finite value (inf) at vertex 2"}},
    // OBJ
    {"obj/empty.obj", {"empty file"}},
    {"obj/index_past_end.obj", {":4:", "vertex index 4 is out of range (3 defined so far)"}},
    {"obj/index_zero.obj", {":4:", "index 0 is invalid"}},
    {"obj/negative_before_first.obj", {":4:", "relative vertex index -4 refers before the first"}},
    {"obj/int64_min_relative_index.obj", {":4:", "relative vertex index -9223372036854775808"}},
    {"obj/index_overflow.obj", {":4:", "cannot parse face corner"}},
    {"obj/texcoord_missing.obj", {":5:", "texture coordinate index 2 is out of range"}},
    {"obj/normal_missing.obj", {":4:", "normal index 1 is out of range (0 defined so far)"}},
    {"obj/bad_number.obj", {":2:", "cannot parse 'zero' as a number"}},
    {"obj/too_few_coordinates.obj", {":2:", "needs 3 coordinates, found 2"}},
    {"obj/nan_vertex.obj", {":2:", "non-finite value"}},
    {"obj/inf_vertex.obj", {":3:", "non-finite value"}},
    {"obj/huge_coordinate.obj", {":2:", "non-finite value"}},
    // PLY
    {"ply/empty.ply", {"empty file"}},
    {"ply/vertex_count_too_large.ply", {"truncated", "element 'face' declares 4 entries"}},
    {"ply/face_count_too_large.ply", {"truncated", "element 'face' declares 9 entries but the file ends after 4"}},
    {"ply/truncated_binary.ply", {"face 2: truncated"}},
    {"ply/huge_vertex_count.ply", {":3:", "claims 1000000000000 entries", "max_elements"}},
    {"ply/negative_count.ply", {":3:", "negative element count"}},
    {"ply/face_index_out_of_range.ply", {":17:", "face 3: vertex index 4 out of range (4 vertices)"}},
    {"ply/face_index_negative.ply", {":14:", "vertex index -1 out of range"}},
    {"ply/missing_end_header.ply", {"unknown header keyword"}},
    {"ply/unknown_format.ply", {"unknown PLY format 'binary_middle_endian'"}},
    {"ply/binary_list_count_past_end.ply", {"face 0: truncated"}},
    {"ply/nan_vertex.ply", {":11:", "not finite"}},
    // STL
    {"stl/empty.stl", {"empty file"}},
    {"stl/wrong_triangle_count.stl", {"truncated binary STL", "declares 100 triangles"}},
    {"stl/huge_triangle_count.stl", {"truncated binary STL", "declares 4294967295 triangles"}},
    {"stl/header_only.stl", {"not an STL file"}},
    {"stl/nan_vertex.stl", {"triangle 1: non-finite coordinate"}},
    {"stl/ascii_truncated.stl", {":16:", "expected 'facet' or 'endsolid'"}},
    {"stl/ascii_two_vertices.stl", {"fewer than 3 vertices"}},
    {"stl/ascii_bad_number.stl", {":6:", "cannot parse 'O'"}},
    // OFF
    {"off/empty.off", {"empty file"}},
    {"off/vertex_count_too_large.off", {"truncated", "declares 9 vertices but the file ends after 8"}},
    {"off/face_count_too_large.off", {"truncated", "declares 7 faces but the file ends after 4"}},
    {"off/huge_count.off", {":2:", "1000000000000 vertices", "max_elements"}},
    {"off/negative_count.off", {":2:", "negative counts"}},
    {"off/index_out_of_range.off", {":10:", "face 3: vertex index 4 out of range (4 vertices)"}},
    {"off/face_size_too_large.off", {":7:", "invalid corner count 3000000000"}},
    {"off/missing_counts.off", {"unexpected end of file", "vertex count"}},
    {"off/nan_vertex.off", {":4:", "not finite"}},
};

/// A valid but awkward input: loaded, converted (exit 0) and reported by
/// `fairmesh info --json` under mesh 0's "welded" object.
struct AwkwardCase {
  const char* file;
  /// In meshes[0].welded; "zero_area" and "repeated_corners" are in its
  /// degenerate_faces, "warnings" counts the file's warnings.
  const char* key;
  int at_least;
};

const std::vector<AwkwardCase> awkward_cases = {
    {"gltf/zero_area_face.gltf", "zero_area", 1},
    {"gltf/nonmanifold_edge.gltf", "nonmanifold_edges", 1},
    {"gltf/isolated_vertex.gltf", "isolated_vertices", 1},
    {"obj/zero_area_face.obj", "zero_area", 1},
    {"obj/duplicate_face.obj", "duplicate_faces", 1},
    {"obj/nonmanifold_edge.obj", "nonmanifold_edges", 1},
    {"obj/isolated_vertex.obj", "isolated_vertices", 1},
    {"ply/isolated_vertex.ply", "isolated_vertices", 1},
    {"off/isolated_vertex.off", "isolated_vertices", 1},
    {"stl/zero_area_face.stl", "repeated_corners", 1},
    {"obj/face_one_vertex.obj", "warnings", 1},  // the 1-corner face is skipped with a warning
    {"obj/invalid_utf8_names.obj", "faces", 4},  // Latin-1 names: still valid JSON and glTF
};

/// Pipeline files: parse_pipeline throws InvalidArgument (CLI exit code 1).
const std::vector<BadCase> bad_pipelines = {
    {"pipeline/not_json.json", {"invalid JSON", "line 1, column 2"}},
    {"pipeline/stages_not_array.json", {"\"stages\" must be an array"}},
    {"pipeline/unknown_stage.json", {"stage 1", "unknown stage 'no_such_stage'"}},
    {"pipeline/stage_name_not_string.json", {"stage 1", "needs a \"stage\" name"}},
    {"pipeline/empty.json", {"invalid JSON"}},
    {"pipeline/number_overflow.json", {"invalid JSON", "number overflow"}},
};
// clang-format on

std::string library_error(const fs::path& p) {
  return fixtures::read_error(p);
}

std::size_t count_lines(const std::string& s) {
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

#ifdef FAIRMESH_CLI
// Registered stages that run with their default options (a stage needing an
// option, e.g. a target file, is a usage error before any input is read).
std::vector<std::string> runnable_stages() {
  std::vector<std::string> out;
  const fs::path good = fs::path(FAIRMESH_TEST_DATA_DIR) / "regressions/obj/isolated_vertex.obj";
  const fs::path dry = fs::path(FAIRMESH_TEST_TMP_DIR) /
                       ("regressions_stage_probe_" + std::to_string(::getpid()) + ".glb");
  for (const std::string& stage : StageRegistry::builtin().names())
    // Stages that run with their defaults on a valid file (fit needs a target
    // and is left out); a real run, not --dry-run, which only validates options.
    if (fixtures::run_cli("-q run --stage " + stage + " " + fixtures::quote(good) + " " +
                          fixtures::quote(dry))
            .code == 0)
      out.push_back(stage);
  return out;
}

// A fresh, empty output folder per case: nothing may appear in it on failure.
fs::path output_dir(const std::string& name) {
  fs::path d = fs::path(FAIRMESH_TEST_TMP_DIR) / "regressions_cli" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

bool is_empty_dir(const fs::path& d) {
  return fs::is_empty(d);
}

// One line on stderr: "fairmesh: error: <file...>: <problem>".
void check_error_line(const fixtures::CliRun& r, const std::string& name,
                      const std::vector<const char*>& fragments) {
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.rfind("fairmesh: error: ", 0) == 0);
  CHECK(r.err.find(name) != std::string::npos);
  for (const char* f : fragments) CHECK(r.err.find(f) != std::string::npos);
  CHECK(r.err.find("internal error") == std::string::npos);
}
#endif

}  // namespace

TEST_CASE("regression corpus: every listed file exists and every input file is listed") {
  std::vector<std::string> listed;
  for (const auto& c : bad_cases) listed.push_back(c.file);
  for (const auto& c : awkward_cases) listed.push_back(c.file);
  for (const auto& c : bad_pipelines) listed.push_back(c.file);
  for (const std::string& f : listed) {
    CAPTURE(f);
    CHECK(fs::is_regular_file(corpus() / f));
  }
  // Mesh inputs found by fuzzing only need to be replayed; hand-made ones must
  // say what they expect. Files named fuzz-* are the fuzzer's.
  for (const char* dir : {"gltf", "obj", "ply", "off", "stl"})
    for (const auto& e : fs::directory_iterator(corpus() / dir)) {
      const std::string rel = std::string(dir) + "/" + e.path().filename().string();
      if (e.path().filename().string().rfind("fuzz-", 0) == 0) continue;
      CAPTURE(rel);
      CHECK(std::find(listed.begin(), listed.end(), rel) != listed.end());
    }
}

TEST_CASE("regression corpus: the library loader refuses each broken file with one clean line") {
  for (const BadCase& c : bad_cases) {
    const fs::path p = corpus() / c.file;
    CAPTURE(c.file);
    const Fingerprint before = fingerprint(p);
    const std::string msg = library_error(p);
    CAPTURE(msg);
    CHECK(msg.find(p.filename().string()) != std::string::npos);
    CHECK(msg.find('\n') == std::string::npos);
    CHECK(msg.rfind("WRONG EXCEPTION", 0) != 0);
    CHECK(msg != "NO ERROR");
    for (const char* f : c.message) CHECK(msg.find(f) != std::string::npos);
    CHECK(fingerprint(p) == before);
  }
}

TEST_CASE("regression corpus: awkward but valid files load and keep their faces") {
  for (const AwkwardCase& c : awkward_cases) {
    CAPTURE(c.file);
    const Scene s = read_scene(corpus() / c.file);
    REQUIRE(s.meshes.size() >= 1);
    std::size_t faces = 0;
    for (const Primitive& p : s.meshes[0].primitives) faces += p.face_count();
    CHECK(faces >= 4);  // every awkward case is a tetrahedron plus its defect
  }
}

TEST_CASE("regression corpus: broken pipeline files are refused naming the file") {
  const StageRegistry registry = StageRegistry::builtin();
  for (const BadCase& c : bad_pipelines) {
    CAPTURE(c.file);
    const std::string source = (corpus() / c.file).string();
    std::string msg = "NO ERROR";
    try {
      (void)parse_pipeline(bytes_of(corpus() / c.file), registry, source);
    } catch (const InvalidArgument& e) {
      msg = e.what();
    }
    CAPTURE(msg);
    CHECK(msg.find(fs::path(c.file).filename().string()) != std::string::npos);
    CHECK(msg.find('\n') == std::string::npos);
    for (const char* f : c.message) CHECK(msg.find(f) != std::string::npos);
  }
}

#ifdef FAIRMESH_CLI

TEST_CASE("regression corpus: the CLI exits 2 with one line, writes nothing, leaves the input") {
  using fixtures::quote;
  using fixtures::run_cli;
  const std::vector<std::string> stages = runnable_stages();
  MESSAGE(stages.size(), " registered stage(s) runnable with defaults, also run on each file");
  std::size_t runs = 0;
  for (const BadCase& c : bad_cases) {
    const fs::path in = corpus() / c.file;
    const std::string name = in.filename().string();
    CAPTURE(c.file);
    const Fingerprint before = fingerprint(in);
    const fs::path out = output_dir(in.stem().string() + "_" + in.extension().string().substr(1));

    auto r = run_cli("info " + quote(in));
    CAPTURE(r.err);
    CHECK(r.code == 2);
    CHECK(r.out.empty());
    check_error_line(r, name, c.message);

    r = run_cli("info --json " + quote(in));
    CHECK(r.code == 2);
    CHECK(r.out.empty());
    check_error_line(r, name, c.message);

    for (const char* ext : {".glb", ".obj"}) {
      r = run_cli("convert " + quote(in) + " " + quote(out / (std::string("out") + ext)));
      CAPTURE(ext);
      CHECK(r.code == 2);
      check_error_line(r, name, c.message);
      ++runs;
    }
    for (const std::string& stage : stages) {
      r = run_cli("-q run --stage " + stage + " " + quote(in) + " " + quote(out / "out.glb"));
      CAPTURE(stage);
      CHECK(r.code == 2);
      check_error_line(r, name, c.message);
      ++runs;
    }
    CHECK(is_empty_dir(out));
    CHECK(fingerprint(in) == before);
  }
  CHECK(runs >= 2 * bad_cases.size());
}

TEST_CASE("regression corpus: the CLI converts awkward files and info reports the defect") {
  using fixtures::quote;
  using fixtures::run_cli;
  const std::vector<std::string> stages = runnable_stages();
  for (const AwkwardCase& c : awkward_cases) {
    const fs::path in = corpus() / c.file;
    CAPTURE(c.file);
    const Fingerprint before = fingerprint(in);
    const fs::path out =
        output_dir("ok_" + in.stem().string() + "_" + in.extension().string().substr(1));

    auto r = run_cli("info --json " + quote(in));
    CAPTURE(r.err);
    REQUIRE(r.code == 0);
    const auto j = nlohmann::json::parse(r.out);
    const auto& w = j["meshes"][0]["welded"];
    const std::string key = c.key;
    const int value = key == "warnings" ? int(j["warnings"].size())
                      : key == "zero_area" || key == "repeated_corners"
                          ? w["degenerate_faces"][key].get<int>()
                          : w[key].get<int>();
    CHECK(value >= c.at_least);

    r = run_cli("-q convert " + quote(in) + " " + quote(out / "out.glb"));
    CHECK(r.code == 0);
    CHECK(r.err.empty());
    const Scene back = read_scene(out / "out.glb");
    CHECK(back.meshes.size() == 1);

    for (const std::string& stage : stages) {
      // A stage may refuse a degenerate mesh (exit 3) but then writes nothing.
      const fs::path staged = out / ("stage_" + stage + ".glb");
      r = run_cli("-q run --stage " + stage + " " + quote(in) + " " + quote(staged));
      CAPTURE(stage);
      CHECK((r.code == 0 || r.code == 3));
      if (r.code == 0) CHECK(fs::exists(staged));
      if (r.code == 3) {
        CHECK(!fs::exists(staged));
        CHECK(count_lines(r.err) == 1);
      }
    }
    CHECK(fingerprint(in) == before);
  }
}

TEST_CASE("regression corpus: the CLI on inputs found by fuzzing: no internal error") {
  using fixtures::quote;
  using fixtures::run_cli;
  std::size_t tried = 0;
  for (const char* dir : {"gltf", "obj", "ply", "off", "stl"})
    for (const auto& e : fs::directory_iterator(corpus() / dir)) {
      if (e.path().filename().string().rfind("fuzz-", 0) != 0) continue;
      CAPTURE(e.path().string());
      const fs::path out = output_dir("fuzz_" + e.path().filename().string());
      auto r = run_cli("info --json " + quote(e.path()));
      CAPTURE(r.err);
      CHECK((r.code == 0 || r.code == 2));
      if (r.code == 0) CHECK(nlohmann::json::accept(r.out));
      r = run_cli("-q convert " + quote(e.path()) + " " + quote(out / "out.gltf"));
      CHECK((r.code == 0 || r.code == 2 || r.code == 4));
      CHECK(r.err.find("internal error") == std::string::npos);
      if (r.code != 0) CHECK(is_empty_dir(out));
      ++tried;
    }
  CHECK(tried >= 2);
}

TEST_CASE("regression corpus: the CLI refuses broken pipeline files with exit code 1") {
  using fixtures::quote;
  using fixtures::run_cli;
  const fs::path in = corpus() / "obj/isolated_vertex.obj";
  for (const BadCase& c : bad_pipelines) {
    const fs::path pipe = corpus() / c.file;
    CAPTURE(c.file);
    const fs::path out = output_dir("pipe_" + pipe.stem().string());
    const Fingerprint before = fingerprint(pipe);
    const auto r = run_cli("run " + quote(pipe) + " " + quote(in) + " " + quote(out / "out.glb"));
    CAPTURE(r.err);
    CHECK(r.code == 1);
    check_error_line(r, pipe.filename().string(), c.message);
    CHECK(is_empty_dir(out));
    CHECK(fingerprint(pipe) == before);
  }
}

TEST_CASE("regression corpus: paths that are not files, and outputs that cannot be written") {
  using fixtures::quote;
  using fixtures::run_cli;
  const fs::path good = corpus() / "obj/isolated_vertex.obj";
  const fs::path out = output_dir("paths");

  // A directory named like a mesh file, as the input: exit 2.
  fs::create_directories(out / "folder.obj");
  auto r = run_cli("info " + quote(out / "folder.obj"));
  CHECK(r.code == 2);
  check_error_line(r, "folder.obj", {"directory"});
  r = run_cli("convert " + quote(out / "folder.obj") + " " + quote(out / "x.glb"));
  CHECK(r.code == 2);
  CHECK(!fs::exists(out / "x.glb"));

  // A missing input: exit 2.
  r = run_cli("convert " + quote(out / "missing.obj") + " " + quote(out / "x.glb"));
  CHECK(r.code == 2);
  check_error_line(r, "missing.obj", {"no such file"});

  // Output into a folder that does not exist: exit 4, nothing created.
  r = run_cli("convert " + quote(good) + " " + quote(out / "nope" / "x.glb"));
  CHECK(r.code == 4);
  check_error_line(r, "x.glb", {"does not exist"});
  CHECK(!fs::exists(out / "nope"));

  // Output path that is a directory: exit 4, the directory is left alone.
  fs::create_directories(out / "taken.glb");
  r = run_cli("convert " + quote(good) + " " + quote(out / "taken.glb"));
  CHECK(r.code == 4);
  check_error_line(r, "taken.glb", {"directory"});
  CHECK(fs::is_directory(out / "taken.glb"));

  // Unknown output extension: usage error (1) before reading anything.
  r = run_cli("convert " + quote(good) + " " + quote(out / "x.fbx"));
  CHECK(r.code == 1);
  check_error_line(r, "x.fbx", {"unknown file extension"});

  // Output folder without write permission: exit 4 (skipped as root, who may write anyway).
  fs::create_directories(out / "readonly");
  fs::permissions(out / "readonly", fs::perms::owner_read | fs::perms::owner_exec);
  std::ofstream probe(out / "readonly" / "probe");
  const bool root_can_write = static_cast<bool>(probe);
  probe.close();
  if (!root_can_write) {
    r = run_cli("convert " + quote(good) + " " + quote(out / "readonly" / "x.glb"));
    CHECK(r.code == 4);
    check_error_line(r, "x.glb", {});
  }
  fs::remove(out / "readonly" / "probe");
  fs::permissions(out / "readonly", fs::perms::owner_all);

  // A previous output survives a failed conversion.
  {
    std::ofstream prev(out / "prev.glb", std::ios::binary);
    prev << "previous output";
  }
  const Fingerprint before = fingerprint(out / "prev.glb");
  r = run_cli("convert " + quote(corpus() / "obj/nan_vertex.obj") + " " + quote(out / "prev.glb"));
  CHECK(r.code == 2);
  CHECK(fingerprint(out / "prev.glb") == before);
  CHECK(std::distance(fs::directory_iterator(out), fs::directory_iterator()) == 4);
}

#endif  // FAIRMESH_CLI

TEST_CASE("every regression input gives a clean error or a readable result (fuzz replay)") {
  fairmesh::fuzz::set_work_dir(fs::path(FAIRMESH_TEST_TMP_DIR) / "regressions_fuzz");
  std::size_t replayed = 0, accepted = 0;
  for (const char* target : {"gltf", "obj", "ply", "off", "stl", "pipeline"}) {
    const fs::path dir = corpus() / target;
    if (!fs::is_directory(dir)) continue;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      const std::string bytes = bytes_of(f);
      CAPTURE(f.string());
      fuzz::Outcome outcome = fuzz::Outcome::rejected;
      CHECK_NOTHROW(outcome = fuzz::run_target(
                        target, reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
      accepted += outcome == fuzz::Outcome::accepted;
      ++replayed;
    }
  }
  MESSAGE(replayed, " regression inputs replayed, ", accepted, " accepted");
  CHECK(replayed >= bad_cases.size() + awkward_cases.size() + bad_pipelines.size());
  // The awkward mesh files are valid: the fuzz bodies must accept them too.
  CHECK(accepted >= awkward_cases.size());
}

TEST_CASE("the fuzz target bodies accept the seeds and refuse garbage") {
  fairmesh::fuzz::set_work_dir(fs::path(FAIRMESH_TEST_TMP_DIR) / "regressions_fuzz");
  const fs::path seeds = fs::path(FAIRMESH_TEST_DATA_DIR).parent_path() / "fuzz" / "seeds";
  using fairmesh::fuzz::Outcome;
  std::size_t accepted = 0;
  for (const char* target : {"gltf", "obj", "ply", "off", "stl", "pipeline"}) {
    for (const auto& e : fs::directory_iterator(seeds / target)) {
      if (e.path().extension() == ".txt") continue;  // inline-step seeds are not pipeline files
      const std::string bytes = bytes_of(e.path());
      CAPTURE(e.path().string());
      CHECK(fuzz::run_target(target, reinterpret_cast<const std::uint8_t*>(bytes.data()),
                             bytes.size()) == Outcome::accepted);
      ++accepted;
    }
    const std::string garbage = "\x01\x02 not a mesh \xff";
    CHECK(fuzz::run_target(target, reinterpret_cast<const std::uint8_t*>(garbage.data()),
                           garbage.size()) == Outcome::rejected);
  }
  CHECK(accepted >= 15);
}

TEST_CASE("deterministic mutations of the seeds give clean errors or readable results") {
  // FAIRMESH_FUZZ_ITERATIONS mutations per seed (default 40); a failing input is
  // written to tmp/regressions_fuzz/failed-TARGET-N to be added to the corpus.
  std::size_t iterations = 40;
  if (const char* env = std::getenv("FAIRMESH_FUZZ_ITERATIONS")) iterations = std::stoul(env);
  const fs::path tmp = fs::path(FAIRMESH_TEST_TMP_DIR) / "regressions_fuzz";
  fuzz::set_work_dir(tmp);
  const fs::path seeds = fs::path(FAIRMESH_TEST_DATA_DIR).parent_path() / "fuzz" / "seeds";
  std::size_t runs = 0, accepted = 0, failed = 0;
  for (const char* target : {"gltf", "obj", "ply", "off", "stl", "pipeline"}) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(seeds / target)) files.push_back(e.path());
    for (const AwkwardCase& c : awkward_cases)
      if (std::string(c.file).rfind(std::string(target) + "/", 0) == 0)
        files.push_back(corpus() / c.file);
    std::sort(files.begin(), files.end());
    for (std::size_t s = 0; s < files.size(); ++s) {
      const std::string seed = bytes_of(files[s]);
      fuzz::Mutator mutator(0x9e3779b97f4a7c15ull * (s + 1) + std::string(target).size());
      for (std::size_t i = 0; i < iterations; ++i) {
        const std::string input = mutator.mutate(seed);
        try {
          accepted += fuzz::run_target(target, reinterpret_cast<const std::uint8_t*>(input.data()),
                                       input.size()) == fuzz::Outcome::accepted;
        } catch (const std::exception& e) {
          const fs::path keep =
              tmp / ("failed-" + std::string(target) + "-" + std::to_string(failed++));
          std::ofstream(keep, std::ios::binary) << input;
          FAIL_CHECK("mutation ", i, " of ", files[s].string(), ": ", std::string(e.what()),
                     " (input kept in ", keep.string(), ")");
        }
        ++runs;
      }
    }
  }
  MESSAGE(runs, " mutated inputs, ", accepted, " accepted, ", failed, " failures");
  CHECK(failed == 0);
  CHECK(accepted > 0);     // some mutations stay valid: the accepted path is exercised
  CHECK(accepted < runs);  // and most do not
}
