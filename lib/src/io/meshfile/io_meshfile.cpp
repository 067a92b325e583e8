// OBJ / PLY / OFF / STL: dispatch, gzip, shared helpers. The format-specific
// readers and writers live in io_obj.cpp, io_ply.cpp, io_off.cpp, io_stl.cpp.

#include <fast_float/fast_float.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <fstream>

#include "io/gltf/gltf_document.hpp"
#include "io/meshfile/meshfile_internal.hpp"

namespace fs = std::filesystem;

namespace fairmesh::detail {

void fail_at(const std::string& file, std::size_t line, const std::string& message) {
  throw InputError(file + ":" + std::to_string(line) + ": " + message);
}

void fail(const std::string& file, const std::string& message) {
  throw InputError(file + ": " + message);
}

const char* parse_double(const char* p, const char* end, double& out) {
  if (p < end && *p == '+') ++p;
  const auto r = fast_float::from_chars(p, end, out);
  return r.ec == std::errc() ? r.ptr : nullptr;
}

bool has_gz_suffix(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".gz";
}

std::string mesh_name_from_path(const std::string& file) {
  fs::path p(file);
  if (has_gz_suffix(p)) p = p.stem();
  return p.stem().string();
}

namespace {

constexpr std::size_t max_inflated_bytes = std::size_t{1} << 34;

std::string inflate_gzip(const std::string& file, const std::string& in) {
  z_stream zs{};
  // 15 + 32: zlib or gzip wrapper, detected automatically.
  if (inflateInit2(&zs, 15 + 32) != Z_OK) fail(file, "cannot initialise gzip decompression");
  std::string out;
  out.resize(std::max<std::size_t>(in.size() * 4, 1 << 16));
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  std::size_t consumed = 0;
  std::size_t produced = 0;
  int ret = Z_OK;
  while (true) {
    if (produced == out.size()) {
      if (out.size() >= max_inflated_bytes) {
        inflateEnd(&zs);
        fail(file, "decompressed data exceed the limit of " + std::to_string(max_inflated_bytes) +
                       " bytes");
      }
      out.resize(std::min(out.size() * 2, max_inflated_bytes));
    }
    const std::size_t in_chunk = std::min<std::size_t>(in.size() - consumed, 1u << 30);
    const std::size_t out_chunk = std::min<std::size_t>(out.size() - produced, 1u << 30);
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data() + consumed));
    zs.avail_in = static_cast<uInt>(in_chunk);
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + produced);
    zs.avail_out = static_cast<uInt>(out_chunk);
    ret = inflate(&zs, Z_NO_FLUSH);
    consumed += in_chunk - zs.avail_in;
    produced += out_chunk - zs.avail_out;
    if (ret == Z_STREAM_END) {
      // Concatenated gzip members are one stream (gzip(1) semantics).
      if (consumed < in.size() && static_cast<unsigned char>(in[consumed]) == 0x1f) {
        inflateReset(&zs);
        continue;
      }
      break;
    }
    if (ret == Z_BUF_ERROR && consumed == in.size() && zs.avail_out != 0) {
      inflateEnd(&zs);
      fail(file, "truncated gzip data");
    }
    if (ret != Z_OK && ret != Z_BUF_ERROR) {
      const std::string msg = zs.msg ? zs.msg : "corrupt data";
      inflateEnd(&zs);
      fail(file, "gzip decompression failed (" + msg + ")");
    }
  }
  inflateEnd(&zs);
  out.resize(produced);
  return out;
}

std::string deflate_gzip(const std::string& in) {
  z_stream zs{};
  // 15 + 16: gzip wrapper.
  if (deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw OutputError("cannot initialise gzip compression");
  std::string out;
  out.resize(deflateBound(&zs, static_cast<uLong>(in.size())) + 64);
  std::size_t consumed = 0;
  std::size_t produced = 0;
  int ret = Z_OK;
  do {
    if (produced == out.size()) out.resize(out.size() * 2);
    const std::size_t in_chunk = std::min<std::size_t>(in.size() - consumed, 1u << 30);
    const std::size_t out_chunk = std::min<std::size_t>(out.size() - produced, 1u << 30);
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data() + consumed));
    zs.avail_in = static_cast<uInt>(in_chunk);
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + produced);
    zs.avail_out = static_cast<uInt>(out_chunk);
    const bool last = consumed + in_chunk == in.size();
    ret = deflate(&zs, last ? Z_FINISH : Z_NO_FLUSH);
    consumed += in_chunk - zs.avail_in;
    produced += out_chunk - zs.avail_out;
    if (ret == Z_STREAM_ERROR) {
      deflateEnd(&zs);
      throw OutputError("gzip compression failed");
    }
  } while (ret != Z_STREAM_END);
  deflateEnd(&zs);
  out.resize(produced);
  return out;
}

}  // namespace

std::string load_mesh_file_bytes(const fs::path& path) {
  std::string bytes = read_file_bytes(path);
  if (bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0x1f &&
      static_cast<unsigned char>(bytes[1]) == 0x8b)
    return inflate_gzip(path.string(), bytes);
  if (has_gz_suffix(path)) fail(path.string(), "not gzip data (the name ends in .gz)");
  return bytes;
}

void write_output_file(const fs::path& path, const std::string& bytes) {
  const bool gz = has_gz_suffix(path);
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw OutputError(path.string() + ": cannot create file");
    if (gz) {
      const std::string packed = deflate_gzip(bytes);
      out.write(packed.data(), static_cast<std::streamsize>(packed.size()));
    } else {
      out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    }
    out.close();
    if (!out) throw OutputError(path.string() + ": write error (disk full?)");
  });
}

const MeshFileSource* mesh_file_source(const Scene& scene) {
  if (!scene.source) return nullptr;
  switch (scene.source_format) {
    case FileFormat::obj:
    case FileFormat::ply:
    case FileFormat::off:
    case FileFormat::stl:
      return scene.source->mesh_file.get();
    default:
      return nullptr;
  }
}

void attach_source(Scene& scene, std::shared_ptr<const MeshFileSource> doc) {
  auto src = std::make_shared<SourceDocument>();
  src->format = doc->format;
  src->mesh_file = std::move(doc);
  scene.source_format = src->format;
  scene.source = std::move(src);
}

WriterInput collect_writer_input(const Scene& scene, const fs::path& path) {
  WriterInput in;
  bool first = true;
  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    const Mesh& mesh = scene.meshes[m];
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) {
      const Primitive& prim = mesh.primitives[p];
      const bool surface = prim.mode == PrimitiveMode::triangles;
      if (!surface && prim.mode != PrimitiveMode::points) continue;
      const AttributeStream* pos = prim.find("POSITION");
      if (pos == nullptr || pos->components != 3) continue;
      const std::string where =
          path.string() + ": mesh " + std::to_string(m) + " primitive " + std::to_string(p);
      const std::size_t nv = pos->count();
      std::size_t nf = 0, ntri = 0;
      if (surface) {
        if (prim.face_sizes.empty()) {
          if (prim.indices.size() % 3 != 0)
            throw OutputError(where + ": index count is not a multiple of 3");
          nf = ntri = prim.indices.size() / 3;
        } else {
          std::size_t sum = 0;
          for (std::uint32_t s : prim.face_sizes) {
            if (s < 3) throw OutputError(where + ": a face has fewer than 3 corners");
            sum += s;
            ntri += s - 2;
          }
          if (sum != prim.indices.size())
            throw OutputError(where + ": face sizes do not add up to the index count");
          nf = prim.face_sizes.size();
        }
        for (std::uint32_t i : prim.indices)
          if (i >= nv) throw OutputError(where + ": index " + std::to_string(i) + " out of range");
      }
      // PLY, STL (and the float data of every reader) are 32-bit: a value no
      // float holds would be written as Inf and not read back.
      for (const AttributeStream& a : prim.attributes)
        for (std::size_t i = 0; i < a.values.size(); ++i)
          if (!(std::fabs(a.values[i]) <= std::numeric_limits<float>::max()))
            throw OutputError(
                where + ": attribute " + a.name + ": value " + std::to_string(a.values[i]) +
                " at vertex " +
                std::to_string(i / static_cast<std::size_t>(std::max(a.components, 1))) +
                " is not a finite 32-bit float");
      for (const AttributeStream& a : prim.attributes)
        if (a.count() != nv &&
            (a.name == "NORMAL" || a.name == "TEXCOORD_0" || a.name == "COLOR_0"))
          throw OutputError(where + ": attribute " + a.name + " has " + std::to_string(a.count()) +
                            " values for " + std::to_string(nv) + " vertices");
      const AttributeStream* nrm = prim.find("NORMAL");
      const AttributeStream* uv = prim.find("TEXCOORD_0");
      const AttributeStream* col = prim.find("COLOR_0");
      const bool has_n = nrm && nrm->components == 3;
      const bool has_uv = uv && uv->components == 2;
      const bool has_c = col && (col->components == 3 || col->components == 4);
      if (first) {
        in.normals = has_n;
        in.texcoords = has_uv;
        in.colors = has_c;
        in.color_components = has_c ? col->components : 0;
        in.colors_u8 = has_c && col->component_type == ComponentType::u8 && col->normalized;
        first = false;
      } else {
        in.normals = in.normals && has_n;
        in.texcoords = in.texcoords && has_uv;
        if (!has_c || col->components != in.color_components) in.colors = false;
        if (has_c && !(col->component_type == ComponentType::u8 && col->normalized))
          in.colors_u8 = false;
      }
      in.parts.push_back({&mesh, &prim, m, p, in.vertex_count});
      in.vertex_count += nv;
      in.face_count += nf;
      in.triangle_count += ntri;
    }
  }
  if (!in.colors) {
    in.color_components = 0;
    in.colors_u8 = false;
  }
  if (in.parts.empty())
    throw OutputError(path.string() +
                      ": nothing to write (the scene has no triangle or point primitives)");
  if (in.vertex_count > std::numeric_limits<std::uint32_t>::max())
    throw OutputError(path.string() + ": more than 2^32 vertices");
  return in;
}

Scene read_mesh_file(const fs::path& path, FileFormat format, const ReadOptions& options) {
  const std::string file = path.string();
  const std::string bytes = load_mesh_file_bytes(path);
  if (bytes.empty()) fail(file, "empty file");
  Scene scene;
  switch (format) {
    case FileFormat::obj:
      scene = read_obj(file, bytes, options);
      break;
    case FileFormat::ply:
      scene = read_ply(file, bytes, options);
      break;
    case FileFormat::off:
      scene = read_off(file, bytes, options);
      break;
    case FileFormat::stl:
      scene = read_stl(file, bytes, options);
      break;
    default:
      throw InvalidArgument(file + ": not a mesh-file format");
  }
  scene.source_format = format;
  scene.source_path = file;
  return scene;
}

void write_mesh_file(const Scene& scene, const fs::path& path, FileFormat format,
                     const WriteOptions& options) {
  const WriterInput in = collect_writer_input(scene, path);
  std::string bytes;
  switch (format) {
    case FileFormat::obj:
      bytes = write_obj(scene, in, options);
      break;
    case FileFormat::ply:
      bytes = write_ply(scene, in, options);
      break;
    case FileFormat::off:
      bytes = write_off(scene, in, options);
      break;
    case FileFormat::stl:
      if (in.triangle_count == 0)
        throw OutputError(path.string() +
                          ": nothing to write (STL holds triangles; the scene has none)");
      bytes = write_stl(scene, in, options);
      break;
    default:
      throw InvalidArgument(path.string() + ": not a mesh-file format");
  }
  write_output_file(path, bytes);
}

}  // namespace fairmesh::detail
