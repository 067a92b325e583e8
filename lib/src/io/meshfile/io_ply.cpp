// Stanford PLY reader and writer: ascii, binary_little_endian and
// binary_big_endian, any element / property layout.
//
// Read: vertex x/y/z (any numeric type), nx/ny/nz, red/green/blue[/alpha]
// (integer types are normalised to [0,1]), texture coordinates as s/t, u/v,
// texture_u/texture_v or texture_s/texture_t (flipped to the glTF convention),
// face vertex_indices / vertex_index lists with any count and index types, and
// tristrips (-1 separated). Other properties and elements, lists included, are
// skipped and reported in Scene::warnings. Values of `float` properties in ASCII
// files are rounded to float, so ASCII and binary copies of a file read equal.

#include <algorithm>
#include <cstring>
#include <memory>

#include "fairmesh/core/version.hpp"
#include "io/meshfile/meshfile_internal.hpp"

namespace fairmesh::detail {

namespace {

enum class PT : std::uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };

std::size_t pt_size(PT t) {
  switch (t) {
    case PT::i8:
    case PT::u8:
      return 1;
    case PT::i16:
    case PT::u16:
      return 2;
    case PT::i32:
    case PT::u32:
    case PT::f32:
      return 4;
    case PT::f64:
      return 8;
  }
  return 0;
}

bool is_integer(PT t) {
  return t != PT::f32 && t != PT::f64;
}

double integer_max(PT t) {
  switch (t) {
    case PT::i8:
      return 127.0;
    case PT::u8:
      return 255.0;
    case PT::i16:
      return 32767.0;
    case PT::u16:
      return 65535.0;
    case PT::i32:
      return 2147483647.0;
    case PT::u32:
      return 4294967295.0;
    default:
      return 1.0;
  }
}

bool parse_pt(std::string_view s, PT& t) {
  if (s == "char" || s == "int8")
    t = PT::i8;
  else if (s == "uchar" || s == "uint8")
    t = PT::u8;
  else if (s == "short" || s == "int16")
    t = PT::i16;
  else if (s == "ushort" || s == "uint16")
    t = PT::u16;
  else if (s == "int" || s == "int32")
    t = PT::i32;
  else if (s == "uint" || s == "uint32")
    t = PT::u32;
  else if (s == "float" || s == "float32")
    t = PT::f32;
  else if (s == "double" || s == "float64")
    t = PT::f64;
  else
    return false;
  return true;
}

// Vertex property roles.
enum Role : int {
  r_none = -1,
  r_x = 0,
  r_y,
  r_z,
  r_nx,
  r_ny,
  r_nz,
  r_red,
  r_green,
  r_blue,
  r_alpha,
  r_u,
  r_v,
  r_count,
  r_indices = 100  // face / tristrips list
};

struct Prop {
  std::string name;
  PT type = PT::f32;
  bool list = false;
  PT count_type = PT::u8;
  int role = r_none;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Prop> props;
  std::size_t line = 0;
  enum Kind { other, vertex, face, tristrips } kind = other;
};

int vertex_role(std::string_view n) {
  if (n == "x") return r_x;
  if (n == "y") return r_y;
  if (n == "z") return r_z;
  if (n == "nx") return r_nx;
  if (n == "ny") return r_ny;
  if (n == "nz") return r_nz;
  if (n == "red" || n == "diffuse_red") return r_red;
  if (n == "green" || n == "diffuse_green") return r_green;
  if (n == "blue" || n == "diffuse_blue") return r_blue;
  if (n == "alpha" || n == "diffuse_alpha") return r_alpha;
  if (n == "s" || n == "u" || n == "texture_u" || n == "texture_s") return r_u;
  if (n == "t" || n == "v" || n == "texture_v" || n == "texture_t") return r_v;
  return r_none;
}

template <class T>
T load(const char* p, bool swap) {
  T v;
  if (!swap) {
    std::memcpy(&v, p, sizeof(T));
  } else {
    char b[sizeof(T)];
    for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
    std::memcpy(&v, b, sizeof(T));
  }
  return v;
}

double load_double(const char* p, PT t, bool swap) {
  switch (t) {
    case PT::i8:
      return static_cast<double>(static_cast<std::int8_t>(*p));
    case PT::u8:
      return static_cast<double>(static_cast<std::uint8_t>(*p));
    case PT::i16:
      return load<std::int16_t>(p, swap);
    case PT::u16:
      return load<std::uint16_t>(p, swap);
    case PT::i32:
      return load<std::int32_t>(p, swap);
    case PT::u32:
      return load<std::uint32_t>(p, swap);
    case PT::f32:
      return static_cast<double>(load<float>(p, swap));
    case PT::f64:
      return load<double>(p, swap);
  }
  return 0;
}

std::int64_t load_int(const char* p, PT t, bool swap) {
  switch (t) {
    case PT::i8:
      return static_cast<std::int8_t>(*p);
    case PT::u8:
      return static_cast<std::uint8_t>(*p);
    case PT::i16:
      return load<std::int16_t>(p, swap);
    case PT::u16:
      return load<std::uint16_t>(p, swap);
    case PT::i32:
      return load<std::int32_t>(p, swap);
    case PT::u32:
      return load<std::uint32_t>(p, swap);
    case PT::f32: {
      const float f = load<float>(p, swap);
      return std::isfinite(f) ? static_cast<std::int64_t>(f) : -1;
    }
    case PT::f64: {
      const double f = load<double>(p, swap);
      return std::isfinite(f) && std::abs(f) < 9e18 ? static_cast<std::int64_t>(f) : -1;
    }
  }
  return 0;
}

class PlyReader {
 public:
  PlyReader(const std::string& file, const std::string& bytes, const ReadOptions& options)
      : file_(file), bytes_(bytes), options_(options) {}
  Scene read();

 private:
  void parse_header();
  // header lines: format, element, property
  void header_format(TextTokens& tok, std::size_t line);
  void header_element(TextTokens& tok, std::size_t line);
  void header_property(TextTokens& tok, std::size_t line);
  // after the header: the vertex element's roles (and skipped properties), the other elements
  void check_vertex_element();
  void check_other_elements();
  void read_binary();
  void read_ascii();
  void begin_vertices(const Element& e);
  void add_face_indices(const std::int64_t* idx, std::size_t n, std::uint64_t face,
                        std::size_t line);
  void add_strip(const std::vector<std::int64_t>& strip, std::uint64_t element, std::size_t line);
  [[noreturn]] void fail_element(const Element& e, std::uint64_t i, const std::string& msg,
                                 std::size_t line) const {
    const std::string where = e.name + " " + std::to_string(i);
    if (line) fail_at(file_, line, where + ": " + msg);
    fail(file_, where + ": " + msg);
  }
  void finish_vertex(std::uint64_t i, const double* v, std::size_t line);
  [[noreturn]] void fail_truncated(const Element& e, std::uint64_t i) const {
    fail(file_, "truncated: element '" + e.name + "' declares " + std::to_string(e.count) +
                    " entries but the file ends after " + std::to_string(i));
  }
  [[noreturn]] void fail_line(std::size_t line, const std::string& msg) const {
    if (line) fail_at(file_, line, msg);
    fail(file_, msg);
  }

  const std::string& file_;
  const std::string& bytes_;
  const ReadOptions& options_;

  enum class Encoding { ascii, le, be } encoding_ = Encoding::ascii;
  std::string encoding_name_;
  std::vector<Element> elements_;
  std::vector<std::string> comments_;
  std::size_t body_ = 0;       // offset of the first body byte
  std::size_t body_line_ = 1;  // line number of the first body line (ascii)

  std::uint64_t nvertices_ = 0;
  bool has_normal_ = false, has_color_ = false, has_alpha_ = false, has_uv_ = false;
  bool color_float_ = true;
  double color_scale_[4] = {1, 1, 1, 1};
  bool double_positions_ = false;
  std::vector<double> pos_, nrm_, col_, uv_;
  std::vector<std::uint32_t> indices_, sizes_;
  bool triangles_only_ = true;
  bool saw_faces_ = false;
  std::size_t short_faces_ = 0;
  std::vector<std::string> warnings_;
};

void PlyReader::header_format(TextTokens& tok, std::size_t line) {
  const std::string_view enc = tok.token();
  const std::string_view ver = tok.token();
  if (enc == "ascii")
    encoding_ = Encoding::ascii;
  else if (enc == "binary_little_endian")
    encoding_ = Encoding::le;
  else if (enc == "binary_big_endian")
    encoding_ = Encoding::be;
  else
    fail_at(file_, line, "unknown PLY format '" + std::string(enc) + "'");
  if (ver != "1.0" && ver != "1")
    fail_at(file_, line, "unsupported PLY version '" + std::string(ver) + "'");
  encoding_name_ = std::string(enc);
}

void PlyReader::header_element(TextTokens& tok, std::size_t line) {
  Element e;
  e.name = std::string(tok.token());
  if (e.name.empty()) fail_at(file_, line, "element without a name");
  const std::int64_t n = tok.integer("an element count");
  if (n < 0) fail_at(file_, line, "negative element count");
  e.count = static_cast<std::uint64_t>(n);
  e.line = line;
  if (e.count > options_.max_elements)
    fail_at(file_, line,
            "element '" + e.name + "' claims " + std::to_string(e.count) +
                " entries, more than the limit of " + std::to_string(options_.max_elements) +
                " (ReadOptions::max_elements)");
  if (e.name == "vertex")
    e.kind = Element::vertex;
  else if (e.name == "face")
    e.kind = Element::face;
  else if (e.name == "tristrips")
    e.kind = Element::tristrips;
  for (const Element& o : elements_)
    if (o.name == e.name) fail_at(file_, line, "element '" + e.name + "' declared twice");
  elements_.push_back(std::move(e));
}

void PlyReader::header_property(TextTokens& tok, std::size_t line) {
  if (elements_.empty()) fail_at(file_, line, "property before any element");
  Element& e = elements_.back();
  Prop prop;
  std::string_view type = tok.token();
  if (type == "list") {
    prop.list = true;
    const std::string_view ct = tok.token();
    if (!parse_pt(ct, prop.count_type) || !is_integer(prop.count_type))
      fail_at(file_, line, "invalid list count type '" + std::string(ct) + "'");
    type = tok.token();
  }
  if (!parse_pt(type, prop.type))
    fail_at(file_, line, "unknown property type '" + std::string(type) + "'");
  prop.name = std::string(tok.token());
  if (prop.name.empty()) fail_at(file_, line, "property without a name");
  if (e.kind == Element::vertex && !prop.list) prop.role = vertex_role(prop.name);
  if ((e.kind == Element::face || e.kind == Element::tristrips) && prop.list &&
      (prop.name == "vertex_indices" || prop.name == "vertex_index"))
    prop.role = r_indices;
  for (const Prop& o : e.props)
    if (o.role != r_none && o.role == prop.role)
      fail_at(file_, line, "duplicate property '" + prop.name + "' in element '" + e.name + "'");
  e.props.push_back(std::move(prop));
}

void PlyReader::parse_header() {
  const char* p = bytes_.data();
  const char* end = p + bytes_.size();
  std::size_t line = 0;
  bool ended = false;
  bool first = true;
  while (p < end) {
    ++line;
    const char* eol =
        static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    if (eol == nullptr) eol = end;
    std::string_view text(p, static_cast<std::size_t>(eol - p));
    while (!text.empty() && is_space(text.back())) text.remove_suffix(1);
    p = eol < end ? eol + 1 : end;
    if (first) {
      if (text != "ply") fail(file_, "not a PLY file (the first line is not 'ply')");
      first = false;
      continue;
    }
    TextTokens tok(file_, text.data(), text.data() + text.size(), line);
    const std::string_view key = tok.token();
    if (key.empty()) continue;
    if (key == "end_header") {
      ended = true;
      break;
    }
    if (key == "comment") {
      if (comments_.size() < 64) comments_.emplace_back(tok.rest_of_line());
    } else if (key == "obj_info") {
      // informational
    } else if (key == "format") {
      header_format(tok, line);
    } else if (key == "element") {
      header_element(tok, line);
    } else if (key == "property") {
      header_property(tok, line);
    } else {
      fail_at(file_, line, "unknown header keyword '" + std::string(key) + "'");
    }
  }
  if (first) fail(file_, "not a PLY file");
  if (!ended) fail(file_, "the header has no 'end_header' line (truncated file?)");
  if (encoding_name_.empty()) fail(file_, "the header has no 'format' line");
  body_ = static_cast<std::size_t>(p - bytes_.data());
  body_line_ = line + 1;
  check_vertex_element();
  check_other_elements();
}

void PlyReader::check_vertex_element() {
  Element* vertex = nullptr;
  for (Element& e : elements_)
    if (e.kind == Element::vertex) vertex = &e;
  if (vertex == nullptr) fail(file_, "no 'vertex' element");
  bool have[r_count] = {};
  for (const Prop& p2 : vertex->props)
    if (p2.role >= 0) have[p2.role] = true;
  if (!have[r_x] || !have[r_y] || !have[r_z])
    fail_at(file_, vertex->line, "the vertex element lacks x, y or z");
  if (vertex->count == 0) fail(file_, "no vertices");
  nvertices_ = vertex->count;
  has_normal_ = have[r_nx] && have[r_ny] && have[r_nz];
  has_color_ = have[r_red] && have[r_green] && have[r_blue];
  has_alpha_ = has_color_ && have[r_alpha];
  has_uv_ = have[r_u] && have[r_v];
  std::vector<std::string> skipped;
  for (Prop& p2 : vertex->props) {
    const int r = p2.role;
    if ((r >= r_nx && r <= r_nz && !has_normal_) || (r >= r_red && r <= r_alpha && !has_color_) ||
        ((r == r_u || r == r_v) && !has_uv_))
      p2.role = r_none;
    if (p2.role == r_none) skipped.push_back(p2.name);
    if (p2.role >= r_x && p2.role <= r_z && p2.type == PT::f64) double_positions_ = true;
    if (p2.role >= r_red && p2.role <= r_alpha) {
      color_scale_[p2.role - r_red] = is_integer(p2.type) ? 1.0 / integer_max(p2.type) : 1.0;
      if (is_integer(p2.type)) color_float_ = false;
    }
  }
  if (!skipped.empty()) {
    std::string list;
    for (const std::string& s : skipped) list += (list.empty() ? "" : ", ") + s;
    warnings_.push_back(file_ + ": vertex properties skipped: " + list);
  }
}

void PlyReader::check_other_elements() {
  for (const Element& e : elements_) {
    if (e.kind == Element::other) {
      warnings_.push_back(file_ + ": element '" + e.name + "' (" + std::to_string(e.count) +
                          ") skipped");
    } else if (e.kind != Element::vertex) {
      bool idx = false;
      std::string list;
      for (const Prop& p2 : e.props) {
        if (p2.role == r_indices)
          idx = true;
        else
          list += (list.empty() ? "" : ", ") + p2.name;
      }
      if (!idx && e.count > 0)
        fail_at(file_, e.line, "element '" + e.name + "' has no vertex_indices list");
      if (!list.empty())
        warnings_.push_back(file_ + ": " + e.name + " properties skipped: " + list);
    }
  }
}

void PlyReader::begin_vertices(const Element& e) {
  const std::size_t n = static_cast<std::size_t>(e.count);
  pos_.resize(n * 3);
  if (has_normal_) nrm_.resize(n * 3);
  if (has_color_) col_.resize(n * (has_alpha_ ? 4 : 3));
  if (has_uv_) uv_.resize(n * 2);
}

void PlyReader::finish_vertex(std::uint64_t i, const double* v, std::size_t line) {
  const std::size_t k = static_cast<std::size_t>(i);
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite(v[r_x + c]))
      fail_line(line, "vertex " + std::to_string(i) + ": non-finite coordinate");
    pos_[k * 3 + static_cast<std::size_t>(c)] = v[r_x + c];
  }
  if (has_normal_)
    for (int c = 0; c < 3; ++c) {
      if (!std::isfinite(v[r_nx + c]))
        fail_line(line, "vertex " + std::to_string(i) + ": non-finite normal");
      nrm_[k * 3 + static_cast<std::size_t>(c)] = v[r_nx + c];
    }
  if (has_color_) {
    const int nc = has_alpha_ ? 4 : 3;
    for (int c = 0; c < nc; ++c) {
      if (!std::isfinite(v[r_red + c]))
        fail_line(line, "vertex " + std::to_string(i) + ": non-finite colour");
      col_[k * static_cast<std::size_t>(nc) + static_cast<std::size_t>(c)] =
          v[r_red + c] * color_scale_[c];
    }
  }
  if (has_uv_) {
    if (!std::isfinite(v[r_u]) || !std::isfinite(v[r_v]))
      fail_line(line, "vertex " + std::to_string(i) + ": non-finite texture coordinate");
    uv_[k * 2] = v[r_u];
    uv_[k * 2 + 1] = 1.0 - v[r_v];
  }
}

void PlyReader::add_face_indices(const std::int64_t* idx, std::size_t n, std::uint64_t face,
                                 std::size_t line) {
  if (n < 3) {
    ++short_faces_;
    return;
  }
  for (std::size_t j = 0; j < n; ++j)
    if (idx[j] < 0 || static_cast<std::uint64_t>(idx[j]) >= nvertices_) {
      const std::string msg = "face " + std::to_string(face) + ": vertex index " +
                              std::to_string(idx[j]) + " out of range (" +
                              std::to_string(nvertices_) + " vertices)";
      if (line) fail_at(file_, line, msg);
      fail(file_, msg);
    }
  for (std::size_t j = 0; j < n; ++j) indices_.push_back(static_cast<std::uint32_t>(idx[j]));
  if (n != 3) triangles_only_ = false;
  sizes_.push_back(static_cast<std::uint32_t>(n));
}

void PlyReader::add_strip(const std::vector<std::int64_t>& strip, std::uint64_t element,
                          std::size_t line) {
  // -1 restarts the strip; orientation alternates within a run.
  std::size_t run = 0;
  std::int64_t a = 0, b = 0;
  for (std::int64_t c : strip) {
    if (c < 0) {
      run = 0;
      continue;
    }
    if (static_cast<std::uint64_t>(c) >= nvertices_) {
      const std::string msg = "tristrips " + std::to_string(element) + ": vertex index " +
                              std::to_string(c) + " out of range (" + std::to_string(nvertices_) +
                              " vertices)";
      if (line) fail_at(file_, line, msg);
      fail(file_, msg);
    }
    if (run >= 2 && a != b && b != c && a != c) {
      const std::int64_t t[3] = {a, b, c};
      const std::int64_t u[3] = {b, a, c};
      add_face_indices(run % 2 == 0 ? t : u, 3, sizes_.size(), line);
    }
    a = b;
    b = c;
    ++run;
  }
}

void PlyReader::read_binary() {
  const bool swap = (encoding_ == Encoding::be) != (std::endian::native == std::endian::big);
  const char* p = bytes_.data() + body_;
  const char* end = bytes_.data() + bytes_.size();
  std::vector<std::int64_t> list;
  for (const Element& e : elements_) {
    std::size_t min_size = 0;
    bool fixed = true;
    for (const Prop& pr : e.props) {
      min_size += pr.list ? pt_size(pr.count_type) : pt_size(pr.type);
      if (pr.list) fixed = false;
    }
    const auto remaining = static_cast<std::uint64_t>(end - p);
    if (min_size > 0 && e.count > remaining / min_size)
      fail(file_, "truncated: element '" + e.name + "' needs at least " +
                      std::to_string(e.count * min_size) + " bytes but only " +
                      std::to_string(remaining) + " remain");
    if (e.kind == Element::vertex) {
      begin_vertices(e);
      std::vector<std::size_t> offsets;
      std::size_t off = 0;
      for (const Prop& pr : e.props) {
        offsets.push_back(off);
        off += pt_size(pr.type);
      }
      double v[r_count] = {};
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (fixed) {
          for (std::size_t k = 0; k < e.props.size(); ++k) {
            const Prop& pr = e.props[k];
            if (pr.role >= 0) v[pr.role] = load_double(p + offsets[k], pr.type, swap);
          }
          p += min_size;
        } else {
          for (const Prop& pr : e.props) {
            if (pr.list) {
              if (static_cast<std::size_t>(end - p) < pt_size(pr.count_type))
                fail_element(e, i, "truncated", 0);
              const std::int64_t n = load_int(p, pr.count_type, swap);
              p += pt_size(pr.count_type);
              if (n < 0) fail_element(e, i, "negative list length", 0);
              const std::uint64_t bytes = static_cast<std::uint64_t>(n) * pt_size(pr.type);
              if (bytes > static_cast<std::uint64_t>(end - p)) fail_element(e, i, "truncated", 0);
              p += bytes;
            } else {
              if (static_cast<std::size_t>(end - p) < pt_size(pr.type))
                fail_element(e, i, "truncated", 0);
              if (pr.role >= 0) v[pr.role] = load_double(p, pr.type, swap);
              p += pt_size(pr.type);
            }
          }
        }
        finish_vertex(i, v, 0);
      }
      continue;
    }
    if (e.kind == Element::face) {
      saw_faces_ = true;
      indices_.reserve(indices_.size() + static_cast<std::size_t>(e.count) * 3);
      sizes_.reserve(sizes_.size() + static_cast<std::size_t>(e.count));
    }
    if (e.kind == Element::other && fixed) {
      p += e.count * min_size;
      continue;
    }
    for (std::uint64_t i = 0; i < e.count; ++i) {
      for (const Prop& pr : e.props) {
        if (!pr.list) {
          if (static_cast<std::size_t>(end - p) < pt_size(pr.type))
            fail_element(e, i, "truncated", 0);
          p += pt_size(pr.type);
          continue;
        }
        if (static_cast<std::size_t>(end - p) < pt_size(pr.count_type))
          fail_element(e, i, "truncated", 0);
        const std::int64_t n = load_int(p, pr.count_type, swap);
        p += pt_size(pr.count_type);
        if (n < 0) fail_element(e, i, "negative list length", 0);
        const std::size_t isz = pt_size(pr.type);
        const std::uint64_t bytes = static_cast<std::uint64_t>(n) * isz;
        if (bytes > static_cast<std::uint64_t>(end - p)) fail_element(e, i, "truncated", 0);
        if (pr.role == r_indices) {
          list.resize(static_cast<std::size_t>(n));
          for (std::int64_t j = 0; j < n; ++j)
            list[static_cast<std::size_t>(j)] = load_int(p + j * isz, pr.type, swap);
          if (e.kind == Element::face)
            add_face_indices(list.data(), list.size(), i, 0);
          else
            add_strip(list, i, 0);
        }
        p += bytes;
      }
    }
  }
  const char* rest = p;
  while (rest < end && is_space(*rest)) ++rest;
  if (rest != end)
    warnings_.push_back(file_ + ": " + std::to_string(end - p) +
                        " bytes after the last element ignored");
}

void PlyReader::read_ascii() {
  TextTokens tok(file_, bytes_.data() + body_, bytes_.data() + bytes_.size(), body_line_);
  std::vector<std::int64_t> list;
  for (const Element& e : elements_) {
    const std::size_t nprops = e.props.size();
    // Every value needs at least one character and one separator.
    const auto remaining = static_cast<std::uint64_t>(tok.end() - tok.pos());
    if (nprops > 0 && e.count > (remaining + 1) / (2 * nprops))
      fail(file_, "truncated: element '" + e.name + "' declares " + std::to_string(e.count) +
                      " entries but only " + std::to_string(remaining) + " bytes remain");
    if (e.kind == Element::vertex) {
      begin_vertices(e);
      double v[r_count] = {};
      for (std::uint64_t i = 0; i < e.count; ++i) {
        if (!tok.skip_ws()) fail_truncated(e, i);
        const std::size_t line = tok.line();
        for (const Prop& pr : e.props) {
          if (pr.list) {
            const std::int64_t n = tok.integer("a list length");
            if (n < 0) fail_element(e, i, "negative list length", tok.line());
            for (std::int64_t j = 0; j < n; ++j)
              if (!tok.skip_token()) fail_element(e, i, "unexpected end of file", tok.line());
          } else if (pr.role >= 0) {
            double x = tok.number("a number");
            if (pr.type == PT::f32) x = static_cast<double>(static_cast<float>(x));
            v[pr.role] = x;
          } else if (!tok.skip_token()) {
            fail_element(e, i, "unexpected end of file", tok.line());
          }
        }
        finish_vertex(i, v, line);
      }
      continue;
    }
    if (e.kind == Element::face) {
      saw_faces_ = true;
      indices_.reserve(indices_.size() + static_cast<std::size_t>(e.count) * 3);
      sizes_.reserve(sizes_.size() + static_cast<std::size_t>(e.count));
    }
    for (std::uint64_t i = 0; i < e.count; ++i) {
      if (!tok.skip_ws() && !e.props.empty()) fail_truncated(e, i);
      const std::size_t line = tok.line();
      for (const Prop& pr : e.props) {
        if (!pr.list) {
          if (!tok.skip_token()) fail_element(e, i, "unexpected end of file", tok.line());
          continue;
        }
        const std::int64_t n = tok.integer("a list length");
        if (n < 0) fail_element(e, i, "negative list length", tok.line());
        if (pr.role == r_indices) {
          if (static_cast<std::uint64_t>(n) > static_cast<std::uint64_t>(tok.end() - tok.pos()))
            fail_element(e, i, "list length " + std::to_string(n) + " exceeds the file",
                         tok.line());
          list.resize(static_cast<std::size_t>(n));
          for (std::int64_t j = 0; j < n; ++j)
            list[static_cast<std::size_t>(j)] = tok.integer("a vertex index");
          if (e.kind == Element::face)
            add_face_indices(list.data(), list.size(), i, line);
          else
            add_strip(list, i, line);
        } else {
          for (std::int64_t j = 0; j < n; ++j)
            if (!tok.skip_token()) fail_element(e, i, "unexpected end of file", tok.line());
        }
      }
    }
  }
  if (tok.skip_ws())
    fail_at(file_, tok.line(),
            "more data than the header declares (element counts disagree with the content)");
}

Scene PlyReader::read() {
  parse_header();
  if (encoding_ == Encoding::ascii)
    read_ascii();
  else
    read_binary();

  Scene scene;
  auto doc = std::make_shared<MeshFileSource>();
  doc->format = FileFormat::ply;
  doc->ply_encoding = encoding_name_;
  doc->ply_double_positions = double_positions_;
  doc->comments = comments_;
  Mesh mesh;
  mesh.name = mesh_name_from_path(file_);
  mesh.source_mesh = 0;
  Primitive prim;
  prim.attributes.push_back(make_stream("POSITION", 3, std::move(pos_)));
  if (has_normal_) prim.attributes.push_back(make_stream("NORMAL", 3, std::move(nrm_)));
  if (has_uv_) prim.attributes.push_back(make_stream("TEXCOORD_0", 2, std::move(uv_)));
  if (has_color_) {
    AttributeStream c = make_stream("COLOR_0", has_alpha_ ? 4 : 3, std::move(col_));
    if (!color_float_) {
      c.component_type = ComponentType::u8;
      c.normalized = true;
    }
    prim.attributes.push_back(std::move(c));
  }
  set_faces_or_points(prim, std::move(indices_), std::move(sizes_), triangles_only_);
  prim.source_primitive = 0;
  mesh.primitives.push_back(std::move(prim));
  scene.meshes.push_back(std::move(mesh));
  scene.warnings = std::move(warnings_);
  if (short_faces_)
    scene.warnings.push_back(file_ + ": " + std::to_string(short_faces_) +
                             " faces with fewer than 3 corners skipped");
  attach_source(scene, std::move(doc));
  return scene;
}

}  // namespace

Scene read_ply(const std::string& file, const std::string& bytes, const ReadOptions& options) {
  PlyReader reader(file, bytes, options);
  return reader.read();
}

std::string write_ply(const Scene& scene, const WriterInput& in, const WriteOptions& options) {
  const MeshFileSource* doc = mesh_file_source(scene);
  const bool binary = options.binary;
  const bool dpos = doc && doc->format == FileFormat::ply && doc->ply_double_positions;
  std::uint32_t max_face = 3;
  for (const auto& part : in.parts)
    for (std::uint32_t s : part.primitive->face_sizes) max_face = std::max(max_face, s);
  const bool big_lists = max_face > 255;
  const bool big_indices = in.vertex_count > 0x7fffffffu;

  OutBuffer out;
  out.data.reserve(in.vertex_count * (binary ? 40 : 60) + in.face_count * (binary ? 13 : 24) + 512);
  out.put("ply\nformat ");
  out.put(binary ? "binary_little_endian" : "ascii");
  out.put(" 1.0\n");
  if (doc && doc->format == FileFormat::ply && !doc->comments.empty()) {
    for (const std::string& c : doc->comments) {
      out.put("comment ");
      out.put(c);
      out.put('\n');
    }
  } else {
    out.put("comment written by fairmesh ");
    out.put(version_string);
    out.put('\n');
  }
  out.put("element vertex ");
  out.uint(in.vertex_count);
  out.put('\n');
  const char* ptype = dpos ? "double" : "float";
  for (const char* n : {"x", "y", "z"}) {
    out.put("property ");
    out.put(ptype);
    out.put(' ');
    out.put(n);
    out.put('\n');
  }
  if (in.normals) out.put("property float nx\nproperty float ny\nproperty float nz\n");
  if (in.texcoords) out.put("property float s\nproperty float t\n");
  const char* ctype = in.colors_u8 ? "uchar" : "float";
  if (in.colors) {
    const char* names[4] = {"red", "green", "blue", "alpha"};
    for (int c = 0; c < in.color_components; ++c) {
      out.put("property ");
      out.put(ctype);
      out.put(' ');
      out.put(names[c]);
      out.put('\n');
    }
  }
  if (in.face_count > 0) {
    out.put("element face ");
    out.uint(in.face_count);
    out.put('\n');
    out.put(big_lists ? "property list uint " : "property list uchar ");
    out.put(big_indices ? "uint" : "int");
    out.put(" vertex_indices\n");
  }
  out.put("end_header\n");

  auto put_float = [&](double v) {
    if (binary) {
      out.bin(static_cast<float>(v));
    } else {
      out.num_f(static_cast<float>(v));
    }
  };
  for (const auto& part : in.parts) {
    const Primitive& prim = *part.primitive;
    const AttributeStream* pos = prim.find("POSITION");
    const AttributeStream* nrm = in.normals ? prim.find("NORMAL") : nullptr;
    const AttributeStream* uv = in.texcoords ? prim.find("TEXCOORD_0") : nullptr;
    const AttributeStream* col = in.colors ? prim.find("COLOR_0") : nullptr;
    const std::size_t n = pos->count();
    for (std::size_t i = 0; i < n; ++i) {
      bool first = true;
      auto sep = [&]() {
        if (!binary && !first) out.put(' ');
        first = false;
      };
      for (int c = 0; c < 3; ++c) {
        sep();
        if (dpos) {
          if (binary)
            out.bin(pos->at(i, c));
          else
            out.num(pos->at(i, c));
        } else {
          put_float(pos->at(i, c));
        }
      }
      if (nrm)
        for (int c = 0; c < 3; ++c) {
          sep();
          put_float(nrm->at(i, c));
        }
      if (uv) {
        sep();
        put_float(uv->at(i, 0));
        sep();
        put_float(1.0 - uv->at(i, 1));
      }
      if (col)
        for (int c = 0; c < in.color_components; ++c) {
          sep();
          if (in.colors_u8) {
            const double v = std::clamp(col->at(i, c), 0.0, 1.0) * 255.0;
            const auto b = static_cast<std::uint8_t>(std::lround(v));
            if (binary)
              out.bin(b);
            else
              out.uint(b);
          } else {
            put_float(col->at(i, c));
          }
        }
      if (!binary) out.put('\n');
    }
  }
  for (const auto& part : in.parts) {
    const Primitive& prim = *part.primitive;
    if (prim.mode != PrimitiveMode::triangles) continue;
    const std::size_t nf = prim.face_count();
    std::size_t c = 0;
    const auto base = static_cast<std::uint32_t>(part.vertex_offset);
    for (std::size_t f = 0; f < nf; ++f) {
      const std::uint32_t s = face_size(prim, f);
      if (binary) {
        if (big_lists)
          out.bin(s);
        else
          out.bin(static_cast<std::uint8_t>(s));
        for (std::uint32_t j = 0; j < s; ++j, ++c) {
          const std::uint32_t idx = base + prim.indices[c];
          if (big_indices)
            out.bin(idx);
          else
            out.bin(static_cast<std::int32_t>(idx));
        }
      } else {
        out.uint(s);
        for (std::uint32_t j = 0; j < s; ++j, ++c) {
          out.put(' ');
          out.uint(base + prim.indices[c]);
        }
        out.put('\n');
      }
    }
  }
  return std::move(out.data);
}

}  // namespace fairmesh::detail
