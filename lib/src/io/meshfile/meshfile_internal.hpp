#pragma once
// Private helpers shared by the OBJ / PLY / OFF / STL readers and writers:
// the source document they keep, fast text scanning with line numbers, number
// formatting, and output buffering with atomic (optionally gzip-compressed) writes.

#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"
#include "io/io_internal.hpp"

namespace fairmesh::detail {

inline constexpr std::uint32_t no_index = std::numeric_limits<std::uint32_t>::max();

/// What an OBJ / PLY / OFF / STL file held beyond the scene model, so that
/// writing the scene back to the same format reproduces it closely.
struct MeshFileSource {
  FileFormat format = FileFormat::obj;
  /// PLY: the format line's encoding ("ascii", "binary_little_endian", ...).
  std::string ply_encoding;
  /// PLY: positions were stored as double (written back as double).
  bool ply_double_positions = false;
  /// PLY "comment" / OBJ leading "#" lines (without the keyword), written back.
  std::vector<std::string> comments;

  // ---- OBJ
  /// Arguments of the `mtllib` statements, in file order.
  std::vector<std::string> obj_mtllibs;
  /// Material names (`usemtl`), indexed by Primitive::material.
  std::vector<std::string> materials;
  /// For each source primitive: the 0-based v / vt / vn line each vertex came
  /// from (no_index: none). Empty when vertex i of the only primitive is v line i.
  struct ObjVertexSource {
    std::vector<std::uint32_t> v, vt, vn;
  };
  std::vector<ObjVertexSource> obj_vertices;
  std::size_t obj_v_count = 0;   ///< number of `v` lines
  std::size_t obj_vt_count = 0;  ///< number of `vt` lines
  std::size_t obj_vn_count = 0;  ///< number of `vn` lines
  /// `v` lines that no face references (only kept when obj_vertices is used).
  struct ObjLooseVertex {
    std::uint32_t index = 0;
    std::array<double, 3> position{};
    std::array<double, 4> color{1, 1, 1, 1};
  };
  std::vector<ObjLooseVertex> obj_unreferenced;
  int obj_color_components = 0;  ///< 0, 3 or 4 numbers after xyz on `v` lines
  /// OpenSubdiv shape-file tags `t crease 2/1 a b s` and `t corner 1/1 v s`:
  /// 0-based `v` line indices, sharpness >= 0 (OpenSubdiv's scale, >= 10 sharp).
  struct ObjCrease {
    std::uint32_t a = 0, b = 0;
    double sharpness = 0;
  };
  struct ObjCorner {
    std::uint32_t v = 0;
    double sharpness = 0;
  };
  std::vector<ObjCrease> obj_creases;
  std::vector<ObjCorner> obj_corners;
};

/// The mesh-file source data of a scene, or null (built in code, or glTF).
const MeshFileSource* mesh_file_source(const Scene& scene);
/// Makes `doc` the scene's opaque source document.
void attach_source(Scene& scene, std::shared_ptr<const MeshFileSource> doc);

/// Reads a whole file, inflating gzip data (detected by its magic bytes).
std::string load_mesh_file_bytes(const std::filesystem::path& path);

/// True if the path ends in ".gz" (case-insensitive).
bool has_gz_suffix(const std::filesystem::path& path);

/// Writes `bytes` atomically to `path`, gzip-compressed if the path ends in .gz.
void write_output_file(const std::filesystem::path& path, const std::string& bytes);

/// Throws InputError "<file>:<line>: <message>".
[[noreturn]] void fail_at(const std::string& file, std::size_t line, const std::string& message);
/// Throws InputError "<file>: <message>".
[[noreturn]] void fail(const std::string& file, const std::string& message);

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}
inline bool is_blank(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}

/// Parses a floating-point number at p (an optional leading '+' is accepted);
/// returns the end or nullptr.
const char* parse_double(const char* p, const char* end, double& out);
/// Parses a decimal integer at p (optional sign); returns the end or nullptr.
inline const char* parse_int(const char* p, const char* end, std::int64_t& out) {
  if (p < end && *p == '+') ++p;
  const auto r = std::from_chars(p, end, out);
  return r.ec == std::errc() ? r.ptr : nullptr;
}

/// Whitespace-separated tokens of a text buffer, counting lines; `comment`
/// (0: none) starts a comment that runs to the end of the line.
class TextTokens {
 public:
  TextTokens(const std::string& file, const char* begin, const char* end, std::size_t line = 1,
             char comment = 0)
      : file_(file), p_(begin), end_(end), line_(line), comment_(comment) {}

  /// Skips whitespace and comments; false at the end of the text.
  bool skip_ws() {
    while (p_ < end_) {
      const char c = *p_;
      if (c == '\n') {
        ++line_;
        ++p_;
      } else if (is_blank(c)) {
        ++p_;
      } else if (comment_ != 0 && c == comment_) {
        while (p_ < end_ && *p_ != '\n') ++p_;
      } else {
        return true;
      }
    }
    return false;
  }
  /// True if another token follows on the current line (comments skipped).
  bool more_on_line() {
    while (p_ < end_ && is_blank(*p_)) ++p_;
    if (p_ < end_ && comment_ != 0 && *p_ == comment_)
      while (p_ < end_ && *p_ != '\n') ++p_;
    return p_ < end_ && *p_ != '\n';
  }
  /// Moves past the end of the current line.
  void skip_line() {
    while (p_ < end_ && *p_ != '\n') ++p_;
    if (p_ < end_) {
      ++p_;
      ++line_;
    }
  }
  /// The rest of the current line (trimmed), consumed up to the newline.
  std::string_view rest_of_line() {
    while (p_ < end_ && is_blank(*p_)) ++p_;
    const char* b = p_;
    while (p_ < end_ && *p_ != '\n') ++p_;
    const char* e = p_;
    while (e > b && is_space(e[-1])) --e;
    return {b, static_cast<std::size_t>(e - b)};
  }
  /// Next token, or an empty view at the end.
  std::string_view token() {
    if (!skip_ws()) return {};
    const char* b = p_;
    while (p_ < end_ && !is_space(*p_) && !(comment_ != 0 && *p_ == comment_)) ++p_;
    return {b, static_cast<std::size_t>(p_ - b)};
  }
  /// The next token without consuming it (whitespace before it is consumed).
  std::string_view peek() {
    const char* p = p_;
    const std::size_t l = line_;
    const std::string_view t = token();
    p_ = p;
    line_ = l;
    return t;
  }
  /// Skips one token; false at the end.
  bool skip_token() { return !token().empty(); }

  /// Next token as a finite double; throws InputError naming `what` otherwise.
  double number(const char* what) {
    if (!skip_ws())
      fail_at(file_, line_, std::string("unexpected end of file (truncated?), expected ") + what);
    double v;
    const char* q = parse_double(p_, end_, v);
    if (q == nullptr || (q < end_ && !is_space(*q) && *q != comment_)) bad_token(what);
    if (!std::isfinite(v))
      fail_at(file_, line_,
              std::string(what) + " is not finite ('" + std::string(current_token()) + "')");
    p_ = q;
    return v;
  }
  /// Next token as an integer; throws InputError naming `what` otherwise.
  std::int64_t integer(const char* what) {
    if (!skip_ws())
      fail_at(file_, line_, std::string("unexpected end of file (truncated?), expected ") + what);
    std::int64_t v;
    const char* q = parse_int(p_, end_, v);
    if (q == nullptr || (q < end_ && !is_space(*q) && *q != comment_)) bad_token(what);
    p_ = q;
    return v;
  }

  [[nodiscard]] std::size_t line() const { return line_; }
  [[nodiscard]] const char* pos() const { return p_; }
  [[nodiscard]] const char* end() const { return end_; }
  [[nodiscard]] const std::string& file() const { return file_; }

 private:
  std::string_view current_token() const {
    const char* e = p_;
    while (e < end_ && !is_space(*e) && e - p_ < 40) ++e;
    return {p_, static_cast<std::size_t>(e - p_)};
  }
  [[noreturn]] void bad_token(const char* what) const {
    fail_at(file_, line_, "cannot parse '" + std::string(current_token()) + "' as " + what);
  }

  const std::string& file_;
  const char* p_;
  const char* end_;
  std::size_t line_;
  char comment_;
};

/// Output buffer with text and little-endian binary helpers.
class OutBuffer {
 public:
  std::string data;

  void put(std::string_view s) { data.append(s); }
  void put(char c) { data.push_back(c); }
  /// Shortest decimal that reads back to the same double.
  void num(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    data.append(buf, r.ptr);
  }
  /// Shortest decimal that reads back to the same float.
  void num_f(float v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    data.append(buf, r.ptr);
  }
  /// Decimal with at most 15 significant digits (values that went through
  /// arithmetic, e.g. flipped texture coordinates, print as they were read).
  void num15(double v) {
    char buf[40];
    const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 15);
    data.append(buf, r.ptr);
  }
  void uint(std::uint64_t v) {
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    data.append(buf, r.ptr);
  }
  template <class T>
  void bin(T v) {
    static_assert(std::is_arithmetic_v<T>);
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if constexpr (std::endian::native == std::endian::big)
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    data.append(b, sizeof(T));
  }
};

/// The surface and point primitives a mesh-file writer emits, in order, with
/// the offset of each primitive's first vertex in the file's vertex list.
struct WriterInput {
  struct Part {
    const Mesh* mesh = nullptr;
    const Primitive* primitive = nullptr;
    std::size_t mesh_index = 0;
    std::size_t primitive_index = 0;
    std::size_t vertex_offset = 0;
  };
  std::vector<Part> parts;
  std::size_t vertex_count = 0;
  std::size_t face_count = 0;      ///< polygons (or triangles)
  std::size_t triangle_count = 0;  ///< after fan triangulation
  /// Attributes present (with the same component count) in every part.
  bool normals = false, texcoords = false, colors = false;
  int color_components = 0;
  bool colors_u8 = false;  ///< every COLOR_0 stream is normalised u8
};

/// Collects the writable primitives of a scene and checks their indices.
/// Throws OutputError naming `path` for inconsistent data.
WriterInput collect_writer_input(const Scene& scene, const std::filesystem::path& path);

/// Corner count of face f of a primitive (3 when face_sizes is empty).
inline std::uint32_t face_size(const Primitive& p, std::size_t f) {
  return p.face_sizes.empty() ? 3u : p.face_sizes[f];
}

// Per-format readers and writers (io_obj.cpp, io_ply.cpp, io_off.cpp, io_stl.cpp).
Scene read_obj(const std::string& file, const std::string& bytes, const ReadOptions& options);
Scene read_ply(const std::string& file, const std::string& bytes, const ReadOptions& options);
Scene read_off(const std::string& file, const std::string& bytes, const ReadOptions& options);
Scene read_stl(const std::string& file, const std::string& bytes, const ReadOptions& options);
std::string write_obj(const Scene& scene, const WriterInput& in, const WriteOptions& options);
std::string write_ply(const Scene& scene, const WriterInput& in, const WriteOptions& options);
std::string write_off(const Scene& scene, const WriterInput& in, const WriteOptions& options);
std::string write_stl(const Scene& scene, const WriterInput& in, const WriteOptions& options);

/// A stream with the given name and component count, f32 storage.
inline AttributeStream make_stream(std::string name, int components, std::vector<double> values) {
  AttributeStream s;
  s.name = std::move(name);
  s.components = components;
  s.component_type = ComponentType::f32;
  s.values = std::move(values);
  return s;
}

/// Mesh name from a file path (its stem without .gz and format extensions).
std::string mesh_name_from_path(const std::string& file);

}  // namespace fairmesh::detail
