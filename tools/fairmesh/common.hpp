#pragma once
// Shared helpers of the fairmesh CLI: exit codes, messages, error mapping.

#include <functional>
#include <string>

#include "fairmesh/io/io.hpp"
#include "fairmesh/scene/scene.hpp"

namespace CLI {
class App;
}

namespace fairmesh::cli {

/// Documented exit codes (also in --help and README.md).
enum ExitCode : int {
  exit_ok = 0,
  exit_usage = 1,       ///< bad command line or options (InvalidArgument)
  exit_input = 2,       ///< unreadable or invalid input (InputError)
  exit_processing = 3,  ///< processing failed (ProcessingError, SolverError)
  exit_output = 4,      ///< the output could not be written (OutputError)
  exit_cancelled = 130  ///< interrupted (Ctrl-C)
};

struct GlobalFlags {
  bool quiet = false;
  bool json = false;
};

/// Runs `body`, mapping fairmesh exceptions to one-line messages on stderr and
/// to exit codes.
int guarded(const std::function<int()>& body);

/// Prints an informational line on stderr unless --quiet.
void log_line(const GlobalFlags& flags, const std::string& line);

/// Reads a whole text file (a pipeline file, ...); throws InputError naming it.
std::string read_text_file(const std::string& path);

/// Writes a text file (e.g. a JSON report) atomically; throws OutputError.
void write_text_file(const std::string& path, const std::string& text);

/// Throws OutputError naming `path` when the folder it would be written to does not
/// exist (checked before any work, so that a long run does not fail at its end).
void check_output_folder(const std::string& path);

/// Throws InvalidArgument when `output` is the same file as `input` and
/// `in_place` was not given (the input file is never modified by accident).
/// Whether two paths name the same file: an existing one (also through links),
/// or, when one does not exist yet, the same normalised absolute path.
bool same_file(const std::string& a, const std::string& b);

/// True when the mesh has a primitive the stages process (triangles or polygons).
bool has_surface(const Mesh& mesh);
void check_not_input(const std::string& input, const std::string& output, bool in_place);

/// Declares --compress keep|none|draco|meshopt (WriteOptions::compression) and
/// --meshopt-{position,normal,texcoord}-bits (WriteOptions::meshopt_filters) on `sub`.
void add_compress_option(CLI::App* sub, WriteCompression& value, MeshoptFilterBits& bits);

}  // namespace fairmesh::cli
