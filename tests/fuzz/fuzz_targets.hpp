#pragma once
// The bodies of the fuzz targets, shared by the libFuzzer binaries
// (tests/fuzz/fuzz_*.cpp) and by the regression test that replays every file of
// tests/data/regressions/ (tests/test_regressions.cpp).
//
// Each body feeds one input to a reader (or the pipeline-file parser) and, when
// the input is accepted, runs what the CLI would do with it: weld every mesh,
// write the scene back in every format, and read the written bytes again.
// A clean fairmesh::Error at any step is the expected outcome for bad input;
// anything else (a crash, a sanitizer report, another exception type, or output
// that fairmesh cannot read back) is a bug. Oracle violations throw
// OracleFailure.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "fairmesh/scene/scene.hpp"

namespace fairmesh::fuzz {

/// A property the fuzz targets check was violated (written output that does not
/// read back, a round trip that changes counts, ...). Never a fairmesh::Error.
class OracleFailure : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

enum class Outcome {
  rejected,  ///< the reader (or parser) refused the input with a fairmesh::Error
  accepted,  ///< read, welded, written and read back
};

/// Where the targets write their temporary outputs (created on first use):
/// a per-process folder under the system temporary directory unless set.
void set_work_dir(const std::filesystem::path& dir);

/// glTF 2.0: the bytes as a .gltf (JSON) or .glb (when they start with the GLB
/// magic), read from memory with relative URIs resolved against an empty folder.
Outcome run_gltf(const std::uint8_t* data, std::size_t size);

/// One mesh-file reader (obj, ply, off or stl), from memory.
Outcome run_mesh_file(FileFormat format, const std::uint8_t* data, std::size_t size);

/// The pipeline-file parser (parse_pipeline) and the inline-step parser
/// (parse_step, on the first line), against the built-in stages and a probe stage
/// with an option of every type. Accepted specs must survive to_json -> parse.
Outcome run_pipeline(const std::uint8_t* data, std::size_t size);

/// Dispatches on a target name: "gltf", "obj", "ply", "off", "stl", "pipeline".
/// Throws std::invalid_argument for an unknown name.
Outcome run_target(const std::string& target, const std::uint8_t* data, std::size_t size);

}  // namespace fairmesh::fuzz
