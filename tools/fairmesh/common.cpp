#include "common.hpp"

#include <unistd.h>

#include <CLI/CLI.hpp>

#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <new>

#include "fairmesh/core/error.hpp"

namespace fairmesh::cli {

int guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const InvalidArgument& e) {
    std::cerr << "fairmesh: error: " << e.what() << "\n";
    return exit_usage;
  } catch (const InputError& e) {
    std::cerr << "fairmesh: error: " << e.what() << "\n";
    return exit_input;
  } catch (const OutputError& e) {
    std::cerr << "fairmesh: error: " << e.what() << "\n";
    return exit_output;
  } catch (const Cancelled&) {
    std::cerr << "fairmesh: cancelled\n";
    return exit_cancelled;
  } catch (const ProcessingError& e) {
    std::cerr << "fairmesh: error: " << e.what() << "\n";
    return exit_processing;
  } catch (const Error& e) {
    std::cerr << "fairmesh: error: " << e.what() << "\n";
    return exit_processing;
  } catch (const std::bad_alloc&) {
    std::cerr << "fairmesh: error: out of memory\n";
    return exit_processing;
  } catch (const std::exception& e) {
    std::cerr << "fairmesh: internal error: " << e.what() << "\n";
    return exit_processing;
  }
}

void log_line(const GlobalFlags& flags, const std::string& line) {
  if (!flags.quiet) std::cerr << line << "\n";
}

std::string read_text_file(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path + ": no such file");
  if (fs::is_directory(path, ec)) throw InputError(path + ": is a directory, not a file");
  if (fs::file_size(path, ec) > (std::uintmax_t{64} << 20))
    throw InputError(path + ": file is too large (over 64 MiB)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open file for reading");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return text;
}

void check_output_folder(const std::string& path) {
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!dir.empty() && !std::filesystem::is_directory(dir, ec))
    throw OutputError(path + ": output folder '" + dir.string() + "' does not exist");
}

void write_text_file(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw OutputError(path + ": output folder '" + dir.string() + "' does not exist");
  const fs::path tmp =
      dir / ("." + target.filename().string() + ".fairmesh-" + std::to_string(::getpid()) + ".tmp");
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.flush();
    if (!out) {
      fs::remove(tmp, ec);
      throw OutputError(path + ": cannot write file");
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    std::error_code ec2;
    fs::remove(tmp, ec2);
    throw OutputError(path + ": cannot write file (" + ec.message() + ")");
  }
}

bool has_surface(const Mesh& mesh) {
  for (const auto& p : mesh.primitives)
    if (p.is_surface()) return true;
  return false;
}

bool same_file(const std::string& a, const std::string& b) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  const fs::path ca = fs::weakly_canonical(fs::absolute(a, ec), ec);
  if (ec) return false;
  const fs::path cb = fs::weakly_canonical(fs::absolute(b, ec), ec);
  return !ec && ca.lexically_normal() == cb.lexically_normal();
}

void check_not_input(const std::string& input, const std::string& output, bool in_place) {
  std::error_code ec;
  if (!in_place && std::filesystem::exists(output, ec) && same_file(input, output))
    throw OutputError(output + ": is the input file; pass --in-place to overwrite it");
}

namespace {

// --meshopt-NAME-bits: the default and the range are MeshoptFilterBits' (checked by
// check_meshopt_filters, so that they are declared once).
void add_filter_bits(CLI::App* sub, const char* name, int& value, int MeshoptFilterBits::*field,
                     const std::string& help) {
  const auto check = [field](const std::string& text) -> std::string {
    MeshoptFilterBits bits;
    try {
      bits.*field = std::stoi(text);
      check_meshopt_filters(bits);
    } catch (const InvalidArgument& e) {
      return e.what();
    } catch (const std::exception&) {
      return "not an integer: " + text;
    }
    return {};
  };
  sub->add_option(std::string("--meshopt-") + name + "-bits", value, help)
      ->check(CLI::Validator(check, "BITS"))
      ->default_val(MeshoptFilterBits{}.*field);
}

}  // namespace

void add_compress_option(CLI::App* sub, WriteCompression& value, MeshoptFilterBits& bits) {
  static const std::map<std::string, WriteCompression> modes = {
      {"keep", WriteCompression::keep},
      {"none", WriteCompression::none},
      {"draco", WriteCompression::draco},
      {"meshopt", WriteCompression::meshopt}};
  sub->add_option("--compress", value,
                  "glTF geometry compression: keep (what the input had), none, draco "
                  "(KHR_draco_mesh_compression) or meshopt (EXT_meshopt_compression)")
      ->transform(CLI::CheckedTransformer(modes, CLI::ignore_case))
      ->default_str("keep");
  add_filter_bits(sub, "position", bits.position, &MeshoptFilterBits::position,
                  "meshopt: POSITION bits, error at most half a step of the mesh's extent / "
                  "(2^BITS-1) (integers) or extent / 2^(BITS+1) (floats); 0 = lossless floats");
  add_filter_bits(sub, "normal", bits.normal, &MeshoptFilterBits::normal,
                  "meshopt: NORMAL/TANGENT OCTAHEDRAL filter bits (int8 up to 8, else int16); "
                  "0 = lossless");
  add_filter_bits(sub, "texcoord", bits.texcoord, &MeshoptFilterBits::texcoord,
                  "meshopt: TEXCOORD_n EXPONENTIAL filter, error at most the UV extent / "
                  "2^(BITS+1); 0 = lossless");
  sub->add_flag("--meshopt-float-positions", bits.float_positions,
                "meshopt: POSITION as EXPONENTIAL-filtered floats (gltfpack's -vpf) instead of "
                "16-bit integers with a dequantising child node per mesh node");
}

}  // namespace fairmesh::cli
