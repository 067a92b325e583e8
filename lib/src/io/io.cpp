#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <fstream>
#include <random>
#include <sstream>
#include <system_error>

#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "io/io_internal.hpp"

namespace fs = std::filesystem;

namespace fairmesh {

namespace {
std::string lower_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}
}  // namespace

FileFormat format_from_path(const fs::path& path) {
  std::string ext = lower_extension(path);
  if (ext == ".gz") {
    // Mesh files may be gzip-compressed: name.ply.gz, name.obj.gz, ...
    const std::string inner = lower_extension(path.stem());
    if (inner == ".obj") return FileFormat::obj;
    if (inner == ".ply") return FileFormat::ply;
    if (inner == ".off") return FileFormat::off;
    if (inner == ".stl") return FileFormat::stl;
    throw InvalidArgument(path.string() + ": unknown file extension '" + inner + ext +
                          "' (gzip is supported for .obj.gz, .ply.gz, .off.gz and .stl.gz)");
  }
  if (ext == ".gltf") return FileFormat::gltf;
  if (ext == ".glb") return FileFormat::glb;
  if (ext == ".obj") return FileFormat::obj;
  if (ext == ".ply") return FileFormat::ply;
  if (ext == ".off") return FileFormat::off;
  if (ext == ".stl") return FileFormat::stl;
  throw InvalidArgument(
      path.string() + ": unknown file extension '" + ext +
      "' (expected .gltf, .glb, .obj, .ply, .off or .stl, optionally .gz for mesh files)");
}

Scene read_scene(const fs::path& path, const ReadOptions& options) {
  FileFormat format;
  try {
    format = format_from_path(path);
  } catch (const InvalidArgument& e) {
    throw InputError(e.what());
  }
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string() + ": no such file");
  if (fs::is_directory(path, ec)) throw InputError(path.string() + ": is a directory, not a file");
  Scene scene = (format == FileFormat::gltf || format == FileFormat::glb)
                    ? detail::read_gltf(path, options)
                    : detail::read_mesh_file(path, format, options);
  scene.source_format = format;
  scene.source_path = path.string();
  detail::decode_crease_tags(scene);
  return scene;
}

void write_scene(const Scene& scene, const fs::path& path, const WriteOptions& options) {
  const FileFormat format = format_from_path(path);
  if (!options.allow_overwrite_input && !scene.source_path.empty()) {
    std::error_code ec;
    if (fs::exists(path, ec) && fs::equivalent(path, scene.source_path, ec))
      throw OutputError(
          path.string() +
          ": refusing to overwrite the input file (WriteOptions::allow_overwrite_input allows it)");
  }
  if (format == FileFormat::gltf || format == FileFormat::glb) {
    detail::write_gltf(scene, path, format, options);
  } else if (scene.source &&
             (scene.source_format == FileFormat::gltf || scene.source_format == FileFormat::glb)) {
    detail::write_mesh_file(detail::flatten_instances(scene), path, format, options);
  } else {
    detail::write_mesh_file(scene, path, format, options);
  }
}

namespace detail {

void write_atomically(const fs::path& path, const std::function<void(const fs::path& tmp)>& write) {
  static std::atomic<unsigned> counter{0};
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw OutputError(path.string() + ": output folder '" + dir.string() + "' does not exist");
  if (fs::is_directory(path, ec)) throw OutputError(path.string() + ": is a directory");
  std::ostringstream name;
  name << "." << path.filename().string() << ".fairmesh-" << ::getpid() << "-" << counter++
       << ".tmp";
  const fs::path tmp = dir / name.str();
  try {
    write(tmp);
  } catch (const Error&) {
    fs::remove(tmp, ec);
    throw;
  } catch (const std::exception& e) {
    fs::remove(tmp, ec);
    throw OutputError(path.string() + ": " + e.what());
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ec2;
    fs::remove(tmp, ec2);
    throw OutputError(path.string() + ": cannot write file (" + ec.message() + ")");
  }
}

std::string read_file_bytes(const fs::path& path, std::size_t max_bytes) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string() + ": no such file");
  if (fs::is_directory(path, ec)) throw InputError(path.string() + ": is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open file for reading");
  in.seekg(0, std::ios::end);
  const auto end = in.tellg();
  if (end < 0) throw InputError(path.string() + ": cannot determine the file size");
  const auto size = static_cast<std::size_t>(end);
  if (size > max_bytes)
    throw InputError(path.string() + ": file is larger than the limit of " +
                     std::to_string(max_bytes) + " bytes");
  in.seekg(0, std::ios::beg);
  std::string data(size, '\0');
  if (size > 0 && !in.read(data.data(), static_cast<std::streamsize>(size)))
    throw InputError(path.string() + ": read error");
  return data;
}

}  // namespace detail
}  // namespace fairmesh
