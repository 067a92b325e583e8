// fairmesh convert IN OUT [--ascii] [--in-place]: read a file and write it in
// the format of OUT's extension. The output is written atomically: on any
// failure no partial file is left and an existing OUT is untouched.

#include <CLI/CLI.hpp>
#include <filesystem>

#include "commands.hpp"
#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"

namespace fairmesh::cli {

void add_convert_command(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string input, output;
    bool ascii = false;
    bool in_place = false;
    bool embed = false;
    WriteCompression compress = WriteCompression::keep;
    MeshoptFilterBits meshopt_bits;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "convert", "Convert between glTF, OBJ, PLY, OFF and STL (format from the extension)");
  sub->add_option("input", args->input, "Input file")->required();
  sub->add_option("output", args->output,
                  "Output file (.gltf .glb .obj .ply .off .stl, mesh files also .gz)")
      ->required();
  sub->add_flag("--ascii", args->ascii, "Write PLY and STL as ASCII (default binary)");
  sub->add_flag("--in-place", args->in_place, "Allow the output to be the input file");
  sub->add_flag("--embed", args->embed, "glTF: embed buffers as data URIs instead of a .bin file");
  add_compress_option(sub, args->compress, args->meshopt_bits);
  sub->callback([args, &ctx] {
    ctx.exit_code = guarded([&] {
      namespace fs = std::filesystem;
      format_from_path(
          args->output);  // an unknown output extension is a usage error: fail before reading
      std::error_code ec;
      if (!args->in_place && fs::exists(args->output, ec) &&
          fs::equivalent(args->input, args->output, ec))
        throw OutputError(args->output +
                          ": refusing to overwrite the input file (use --in-place to allow it)");
      const Scene scene = read_scene(args->input);
      for (const std::string& w : scene.warnings) log_line(ctx.flags, "fairmesh: warning: " + w);
      write_scene(scene, args->output,
                  {.embed_buffers = args->embed,
                   .binary = !args->ascii,
                   .allow_overwrite_input = args->in_place,
                   .compression = args->compress,
                   .meshopt_filters = args->meshopt_bits});
      std::size_t vertices = 0, faces = 0;
      for (const Mesh& m : scene.meshes)
        for (const Primitive& p : m.primitives) {
          vertices += p.vertex_count();
          faces += p.face_count();
        }
      log_line(ctx.flags,
               "fairmesh: wrote " + args->output + " (" + std::to_string(scene.meshes.size()) +
                   (scene.meshes.size() == 1 ? " mesh, " : " meshes, ") + std::to_string(vertices) +
                   " vertices, " + std::to_string(faces) + " faces read)");
      return exit_ok;
    });
  });
}

}  // namespace fairmesh::cli
