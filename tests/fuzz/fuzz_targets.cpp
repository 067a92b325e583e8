#include "fuzz_targets.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <optional>
#include <string_view>
#include <system_error>

#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "fairmesh/pipeline/pipeline.hpp"
#include "fairmesh/scene/weld.hpp"
#include "io/io_internal.hpp"
#include "io/meshfile/meshfile_internal.hpp"

namespace fs = std::filesystem;

namespace fairmesh::fuzz {

namespace {

fs::path& work_dir_storage() {
  static fs::path dir;
  return dir;
}

// in/: the folder relative URIs of fuzzed glTF resolve against; never written.
// out/: outputs of the current input, removed after each input.
const fs::path& work_dir() {
  fs::path& dir = work_dir_storage();
  if (dir.empty())
    dir = fs::temp_directory_path() / ("fairmesh-fuzz-" + std::to_string(::getpid()));
  static fs::path created;
  if (created != dir) {
    fs::create_directories(dir / "in");
    fs::create_directories(dir / "out");
    created = dir;
  }
  return dir;
}

void clear_outputs() {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(work_dir() / "out", ec)) fs::remove_all(e.path(), ec);
}

struct OutputsCleaner {
  ~OutputsCleaner() { clear_outputs(); }
};

[[noreturn]] void oracle(const std::string& what) {
  throw OracleFailure(what);
}

std::string as_string(const std::uint8_t* data, std::size_t size) {
  return size == 0 ? std::string() : std::string(reinterpret_cast<const char*>(data), size);
}

const char* extension(FileFormat f) {
  switch (f) {
    case FileFormat::gltf:
      return ".gltf";
    case FileFormat::glb:
      return ".glb";
    case FileFormat::obj:
      return ".obj";
    case FileFormat::ply:
      return ".ply";
    case FileFormat::off:
      return ".off";
    case FileFormat::stl:
      return ".stl";
  }
  return ".bin";
}

// Welds every mesh (what every stage does first) and writes the positions back
// moved by a uniform scale, so writers take their "modified data" paths.
Scene welded_and_moved(const Scene& scene) {
  Scene moved = scene;
  for (std::size_t m = 0; m < moved.meshes.size(); ++m) {
    Mesh& mesh = moved.meshes[m];
    WeldedMesh w;
    try {
      w = weld(mesh);
    } catch (const Error& e) {
      oracle("weld refused mesh " + std::to_string(m) + " that the reader accepted: " + e.what());
    }
    for (auto v : w.mesh.vertices()) w.mesh.set_point(v, w.mesh.point(v) * 1.5);
    unweld_positions(w, mesh);
  }
  return moved;
}

// Same meshes, primitives, vertex and index counts.
void check_same_counts(const Scene& a, const Scene& b, const std::string& what) {
  if (a.meshes.size() != b.meshes.size())
    oracle(what + ": " + std::to_string(a.meshes.size()) + " meshes written, " +
           std::to_string(b.meshes.size()) + " read back");
  for (std::size_t m = 0; m < a.meshes.size(); ++m) {
    const auto& pa = a.meshes[m].primitives;
    const auto& pb = b.meshes[m].primitives;
    if (pa.size() != pb.size())
      oracle(what + ": mesh " + std::to_string(m) + ": primitive count changed");
    for (std::size_t p = 0; p < pa.size(); ++p) {
      if (pa[p].vertex_count() != pb[p].vertex_count() ||
          pa[p].indices.size() != pb[p].indices.size() || pa[p].mode != pb[p].mode)
        oracle(what + ": mesh " + std::to_string(m) + " primitive " + std::to_string(p) +
               ": vertex/index count or mode changed (" + std::to_string(pa[p].vertex_count()) +
               "/" + std::to_string(pa[p].indices.size()) + " written, " +
               std::to_string(pb[p].vertex_count()) + "/" + std::to_string(pb[p].indices.size()) +
               " read back)");
    }
  }
}

// Writes `scene` to `path`; a clean OutputError/InvalidArgument is fine. What
// was written must read back. Returns the scene read back, if any.
std::optional<Scene> write_and_reread(const Scene& scene, const fs::path& path) {
  try {
    write_scene(scene, path);
  } catch (const OutputError&) {
    if (fs::exists(path)) oracle(path.string() + ": OutputError but the file exists");
    return std::nullopt;
  }
  try {
    return read_scene(path);
  } catch (const Error& e) {
    oracle("written file does not read back: " + std::string(e.what()));
  }
}

Scene read_mesh_bytes(FileFormat format, const std::string& file, const std::string& bytes) {
  if (bytes.empty()) detail::fail(file, "empty file");
  const ReadOptions options;
  switch (format) {
    case FileFormat::obj:
      return detail::read_obj(file, bytes, options);
    case FileFormat::ply:
      return detail::read_ply(file, bytes, options);
    case FileFormat::off:
      return detail::read_off(file, bytes, options);
    case FileFormat::stl:
      return detail::read_stl(file, bytes, options);
    default:
      throw std::invalid_argument("not a mesh-file format");
  }
}

// Mesh-file writers in memory: every format, read back by its reader.
void write_mesh_formats(const Scene& scene, const std::string& what) {
  const fs::path name = "written";
  detail::WriterInput in;
  try {
    in = detail::collect_writer_input(scene, name);
  } catch (const OutputError&) {
    return;  // nothing writable (no triangle or point primitives)
  }
  for (const FileFormat f : {FileFormat::obj, FileFormat::ply, FileFormat::off, FileFormat::stl}) {
    for (const bool binary : {true, false}) {
      if (!binary && f != FileFormat::ply && f != FileFormat::stl) continue;
      if (f == FileFormat::stl && in.triangle_count == 0) continue;
      const WriteOptions wo{.binary = binary};
      std::string bytes;
      try {
        switch (f) {
          case FileFormat::obj:
            bytes = detail::write_obj(scene, in, wo);
            break;
          case FileFormat::ply:
            bytes = detail::write_ply(scene, in, wo);
            break;
          case FileFormat::off:
            bytes = detail::write_off(scene, in, wo);
            break;
          default:
            bytes = detail::write_stl(scene, in, wo);
            break;
        }
      } catch (const OutputError&) {
        continue;
      }
      const std::string file = std::string("written") + extension(f);
      try {
        const Scene back = read_mesh_bytes(f, file, bytes);
        std::size_t vertices = 0;
        for (const Mesh& m : back.meshes)
          for (const Primitive& p : m.primitives) vertices += p.vertex_count();
        // STL is a triangle soup and OBJ may split vertices by corner; the
        // others keep the vertex list.
        if ((f == FileFormat::ply || f == FileFormat::off) && vertices != in.vertex_count)
          oracle(what + " -> " + file + ": " + std::to_string(in.vertex_count) +
                 " vertices written, " + std::to_string(vertices) + " read back");
      } catch (const Error& e) {
        oracle(what + " -> " + file + (binary ? "" : " (ascii)") +
               " does not read back: " + e.what());
      }
    }
  }
}

StageRegistry fuzz_registry() {
  StageRegistry r = StageRegistry::builtin();
  StageInfo probe;
  probe.name = "fuzz_probe";
  probe.summary = "an option of every type, for the pipeline-file fuzz target";
  probe.options = {
      {.name = "flag", .type = OptionType::boolean, .default_value = false},
      {.name = "count", .type = OptionType::integer, .default_value = 3LL, .min = 1, .max = 100},
      {.name = "weight",
       .type = OptionType::number,
       .default_value = 0.5,
       .min = 0,
       .max = 1,
       .min_exclusive = true},
      {.name = "mode",
       .type = OptionType::choice,
       .default_value = std::string("a"),
       .choices = {"a", "b"}},
      {.name = "label", .type = OptionType::text, .default_value = std::string()},
  };
  struct Noop : Stage {
    std::string name() const override { return "fuzz_probe"; }
    StageReport run(Mesh&, const StageContext&) const override { return {}; }
  };
  probe.create = [](const StageOptions&) { return std::make_unique<Noop>(); };
  r.add(std::move(probe));
  return r;
}

}  // namespace

void set_work_dir(const fs::path& dir) {
  work_dir_storage() = dir;
}

Outcome run_gltf(const std::uint8_t* data, std::size_t size) {
  const fs::path dir = work_dir();
  const OutputsCleaner cleaner;
  Scene scene;
  try {
    scene = detail::read_gltf_bytes(as_string(data, size), dir / "in" / "input.gltf", {});
  } catch (const InputError&) {
    return Outcome::rejected;
  }
  // As read: a lossless round trip through .glb keeps every count.
  if (auto back = write_and_reread(scene, dir / "out" / "same.glb"))
    check_same_counts(scene, *back, "glTF -> .glb");
  // Welded and moved: .gltf with a .bin beside it, and the flattened mesh file.
  const Scene moved = welded_and_moved(scene);
  if (auto back = write_and_reread(moved, dir / "out" / "moved.gltf"))
    check_same_counts(moved, *back, "glTF (moved) -> .gltf");
  const FileFormat mesh_format =
      std::array{FileFormat::obj, FileFormat::ply, FileFormat::off, FileFormat::stl}[size % 4];
  write_and_reread(moved, dir / "out" / (std::string("moved") + extension(mesh_format)));
  return Outcome::accepted;
}

Outcome run_mesh_file(FileFormat format, const std::uint8_t* data, std::size_t size) {
  const std::string file = std::string("input") + extension(format);
  Scene scene;
  try {
    scene = read_mesh_bytes(format, file, as_string(data, size));
  } catch (const InputError&) {
    return Outcome::rejected;
  }
  scene.source_format = format;
  scene.source_path = file;
  write_mesh_formats(scene, file);
  const Scene moved = welded_and_moved(scene);
  write_mesh_formats(moved, file + " (moved)");
  // glTF from a mesh file: a minimal document, read back with the same counts.
  const fs::path dir = work_dir();
  const OutputsCleaner cleaner;
  if (auto back = write_and_reread(moved, dir / "out" / "moved.glb")) {
    if (back->meshes.size() != 1 && !moved.meshes.empty() &&
        back->meshes.size() != moved.meshes.size())
      oracle(file + " -> .glb: mesh count changed");
  }
  return Outcome::accepted;
}

Outcome run_pipeline(const std::uint8_t* data, std::size_t size) {
  static const StageRegistry registry = fuzz_registry();
  const std::string text = as_string(data, size);
  // Inline steps (--stage NAME:opt=value,...): the first line.
  // --dry-run prints the parsed steps: any option text (not necessarily UTF-8)
  // must serialize.
  try {
    const PipelineStep step =
        parse_step(std::string_view(text).substr(0, text.find('\n')), registry);
    (void)to_json(PipelineSpec{.steps = {step}});
  } catch (const InvalidArgument&) {
  }
  PipelineSpec spec;
  try {
    spec = parse_pipeline(text, registry, "fuzz.json");
  } catch (const InvalidArgument&) {
    return Outcome::rejected;
  }
  // What --dry-run prints must parse back to the same spec.
  const std::string json = to_json(spec);
  try {
    const PipelineSpec again = parse_pipeline(json, registry, "to_json");
    if (to_json(again) != json) oracle("to_json -> parse_pipeline changed the spec");
  } catch (const InvalidArgument& e) {
    oracle("to_json output does not parse back: " + std::string(e.what()) + "\n" + json);
  }
  return Outcome::accepted;
}

Outcome run_target(const std::string& target, const std::uint8_t* data, std::size_t size) {
  if (target == "gltf") return run_gltf(data, size);
  if (target == "obj") return run_mesh_file(FileFormat::obj, data, size);
  if (target == "ply") return run_mesh_file(FileFormat::ply, data, size);
  if (target == "off") return run_mesh_file(FileFormat::off, data, size);
  if (target == "stl") return run_mesh_file(FileFormat::stl, data, size);
  if (target == "pipeline") return run_pipeline(data, size);
  throw std::invalid_argument("unknown fuzz target '" + target + "'");
}

}  // namespace fairmesh::fuzz
