// Wavefront OBJ reader and writer.
//
// Reading: v (with optional r g b [a] after x y z), vt, vn, f with v, v/vt, v//vn,
// v/vt/vn corners and negative (relative) indices, polygons; usemtl makes one
// primitive per material, mtllib is remembered; g/o/s/mg are tolerated, l/p and
// free-form statements are skipped and reported in Scene::warnings.
//
// Subdivision tags in OpenSubdiv's shape-file syntax, `t NAME NINT/NFLOAT[/NSTRING]
// ints... floats... [strings...]` with 0-based vertex indices: `t crease` (int
// pairs a b, one sharpness for all pairs or one per pair) and `t corner` (vertices,
// one sharpness or one each) are kept in MeshFileSource and become the cage's
// edge / vertex sharpness in `fairmesh subdivide` and `fit`; other tags (hole,
// interpolateboundary, ...) are skipped with a warning. The writer writes the
// tags back while the mesh still has the file's vertices and the tagged edges.
//
// Vertex layout: when the file has one material group and no face uses vt or vn,
// vertex i of the primitive is `v` line i (unreferenced vertices kept). Otherwise
// the vertices of a primitive are its distinct (v, vt, vn) corners in order of
// first use, and MeshFileSource::obj_vertices remembers where each came from, so
// writing OBJ back emits the v / vt / vn lines in their original order.
//
// Texture coordinates are flipped to the glTF convention (v_gltf = 1 - v_obj) on
// reading and back on writing.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <memory>

#include "fairmesh/core/version.hpp"
#include "io/meshfile/meshfile_internal.hpp"

namespace fairmesh::detail {

namespace {

struct Corner {
  std::uint32_t v, vt, vn;
};

struct Group {
  int material = -1;
  std::vector<Corner> corners;
  std::vector<std::uint32_t> sizes;
  bool triangles_only = true;
  std::size_t with_vt = 0, with_vn = 0;
};

/// Open-addressing hash map (v, vt, vn) -> vertex index.
class CornerMap {
 public:
  explicit CornerMap(std::size_t expected) {
    std::size_t cap = 16;
    while (cap < expected * 2) cap <<= 1;
    slots_.assign(cap, Slot{no_index, 0, 0, 0});
    mask_ = cap - 1;
  }
  /// Returns the index of `c`, inserting it with `next` if absent (then
  /// `inserted` is set).
  std::uint32_t get(const Corner& c, std::uint32_t next, bool& inserted) {
    std::size_t h = hash(c) & mask_;
    while (true) {
      Slot& s = slots_[h];
      if (s.v == no_index) {
        s = Slot{c.v, c.vt, c.vn, next};
        inserted = true;
        return next;
      }
      if (s.v == c.v && s.vt == c.vt && s.vn == c.vn) {
        inserted = false;
        return s.id;
      }
      h = (h + 1) & mask_;
    }
  }

 private:
  struct Slot {
    std::uint32_t v, vt, vn, id;
  };
  static std::size_t hash(const Corner& c) {
    std::uint64_t h = c.v * 0x9E3779B97F4A7C15ull;
    h ^= (c.vt + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full;
    h ^= (c.vn + 0x165667B19E3779F9ull) * 0x27D4EB2F165667C5ull;
    h ^= h >> 29;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 32;
    return static_cast<std::size_t>(h);
  }
  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
};

class ObjParser {
 public:
  ObjParser(const std::string& file, const ReadOptions& options) : file_(file), options_(options) {}

  Scene parse(const std::string& bytes);

 private:
  void statement(const char* b, const char* e);
  void parse_vertex(const char* p, const char* e);
  void parse_face(const char* p, const char* e);
  void parse_tag(const char* p, const char* e);
  int numbers(const char* p, const char* e, double* out, int max, const char* what);
  std::uint32_t resolve(std::int64_t idx, std::size_t count, const char* what);
  void check_count(std::size_t n, const char* what) {
    if (n > options_.max_elements)
      fail_at(file_, line_,
              std::string("more than ") + std::to_string(options_.max_elements) + " " + what +
                  " (ReadOptions::max_elements)");
  }
  Group& group() {
    if (current_ < 0) {
      current_ = find_group(-1);
    }
    return groups_[static_cast<std::size_t>(current_)];
  }
  int find_group(int material) {
    for (std::size_t i = 0; i < groups_.size(); ++i)
      if (groups_[i].material == material) return static_cast<int>(i);
    groups_.push_back(Group{.material = material});
    return static_cast<int>(groups_.size() - 1);
  }
  /// Builds the scene from what was read: the source document (tags checked
  /// against the vertex count), then one primitive over all v lines where the
  /// faces allow it, else one per material group.
  Scene build();
  std::shared_ptr<MeshFileSource> source_document();
  AttributeStream color_stream(const std::vector<double>& c4) const;
  void build_single_primitive(Mesh& mesh);
  void build_group_primitive(const Group& g, Mesh& mesh, MeshFileSource& doc, Scene& scene,
                             std::vector<char>& referenced);
  void build_split_primitives(Mesh& mesh, MeshFileSource& doc, Scene& scene);
  void add_skip_warnings(Scene& scene) const;

  const std::string& file_;
  const ReadOptions& options_;
  std::size_t line_ = 0;
  bool seen_statement_ = false;

  std::vector<double> pos_;  // 3 per v
  std::vector<double> col_;  // 4 per v when any v has colours
  std::vector<char> has_col_;
  int color_components_ = 0;  // max over v lines (3 or 4)
  std::vector<double> uv_;    // 2 per vt
  std::vector<double> nrm_;   // 3 per vn
  std::size_t nv_ = 0, nvt_ = 0, nvn_ = 0;

  std::vector<Group> groups_;
  int current_ = -1;
  std::vector<std::string> materials_;
  std::vector<std::string> mtllibs_;
  std::vector<std::string> object_names_;
  std::vector<std::string> comments_;
  std::vector<MeshFileSource::ObjCrease> creases_;
  std::vector<MeshFileSource::ObjCorner> corners_;
  std::vector<std::size_t> crease_lines_, corner_lines_;  // for range errors in build()

  std::size_t skipped_lines_ = 0, skipped_points_ = 0, short_faces_ = 0;
  std::map<std::string, std::size_t> unsupported_;
};

int ObjParser::numbers(const char* p, const char* e, double* out, int max, const char* what) {
  int n = 0;
  while (true) {
    while (p < e && is_blank(*p)) ++p;
    if (p >= e) break;
    if (n == max) fail_at(file_, line_, std::string("too many numbers on a '") + what + "' line");
    double v;
    const char* q = parse_double(p, e, v);
    if (q == nullptr || (q < e && !is_blank(*q))) {
      const char* t = p;
      while (t < e && !is_blank(*t)) ++t;
      fail_at(file_, line_, "cannot parse '" + std::string(p, t) + "' as a number");
    }
    if (!std::isfinite(v))
      fail_at(file_, line_, std::string("non-finite value on a '") + what + "' line");
    out[n++] = v;
    p = q;
  }
  return n;
}

std::uint32_t ObjParser::resolve(std::int64_t idx, std::size_t count, const char* what) {
  // Indices refer to elements defined earlier in the file (absolute from 1, or
  // relative: -1 is the last one).
  if (idx > 0) {
    if (static_cast<std::uint64_t>(idx) > count)
      fail_at(file_, line_,
              std::string(what) + " index " + std::to_string(idx) + " is out of range (" +
                  std::to_string(count) + " defined so far)");
    return static_cast<std::uint32_t>(idx - 1);
  }
  if (idx == 0)
    fail_at(file_, line_, std::string(what) + " index 0 is invalid (OBJ indices start at 1)");
  // Negated in unsigned arithmetic: -INT64_MIN does not fit an int64.
  if (std::uint64_t{0} - static_cast<std::uint64_t>(idx) > count)
    fail_at(file_, line_,
            std::string("relative ") + what + " index " + std::to_string(idx) +
                " refers before the first " + what + " (" + std::to_string(count) +
                " defined so far)");
  return static_cast<std::uint32_t>(static_cast<std::int64_t>(count) + idx);
}

void ObjParser::parse_vertex(const char* p, const char* e) {
  double v[7];
  const int n = numbers(p, e, v, 7, "v");
  if (n < 3) fail_at(file_, line_, "a 'v' line needs 3 coordinates, found " + std::to_string(n));
  if (n == 5)
    fail_at(file_, line_, "a 'v' line with 5 numbers (expected x y z [w] or x y z r g b [a])");
  check_count(nv_ + 1, "vertices");
  pos_.insert(pos_.end(), {v[0], v[1], v[2]});
  if (n >= 6) {
    if (col_.empty() && nv_ > 0) {
      col_.assign(nv_ * 4, 1.0);
      has_col_.assign(nv_, 0);
    }
    col_.insert(col_.end(), {v[3], v[4], v[5], n == 7 ? v[6] : 1.0});
    has_col_.push_back(1);
    color_components_ = std::max(color_components_, n == 7 ? 4 : 3);
  } else if (!col_.empty()) {
    col_.insert(col_.end(), {1.0, 1.0, 1.0, 1.0});
    has_col_.push_back(0);
  }
  ++nv_;
}

void ObjParser::parse_face(const char* p, const char* e) {
  Group& g = group();
  const std::size_t start = g.corners.size();
  while (true) {
    while (p < e && is_blank(*p)) ++p;
    if (p >= e) break;
    const char* tok = p;
    std::int64_t iv = 0, it = 0, in = 0;
    bool has_t = false, has_n = false;
    const char* q = parse_int(p, e, iv);
    bool ok = q != nullptr;
    if (ok && q < e && *q == '/') {
      ++q;
      if (q < e && *q != '/' && !is_blank(*q)) {
        q = parse_int(q, e, it);
        ok = q != nullptr;
        has_t = true;
      }
      if (ok && q < e && *q == '/') {
        ++q;
        q = parse_int(q, e, in);
        ok = q != nullptr;
        has_n = true;
      }
    }
    if (!ok || (q < e && !is_blank(*q))) {
      const char* t = tok;
      while (t < e && !is_blank(*t)) ++t;
      g.corners.resize(start);
      fail_at(file_, line_, "cannot parse face corner '" + std::string(tok, t) + "'");
    }
    Corner c{resolve(iv, nv_, "vertex"), has_t ? resolve(it, nvt_, "texture coordinate") : no_index,
             has_n ? resolve(in, nvn_, "normal") : no_index};
    if (has_t) ++g.with_vt;
    if (has_n) ++g.with_vn;
    g.corners.push_back(c);
    p = q;
  }
  const std::size_t n = g.corners.size() - start;
  if (n < 3) {
    // A face of 1 or 2 corners is not a surface: skip it like l/p statements.
    for (std::size_t i = start; i < g.corners.size(); ++i) {
      if (g.corners[i].vt != no_index) --g.with_vt;
      if (g.corners[i].vn != no_index) --g.with_vn;
    }
    g.corners.resize(start);
    ++short_faces_;
    return;
  }
  check_count(g.sizes.size() + 1, "faces");
  if (n != 3) g.triangles_only = false;
  g.sizes.push_back(static_cast<std::uint32_t>(n));
}

void ObjParser::parse_tag(const char* p, const char* e) {
  auto token = [&]() {
    while (p < e && is_blank(*p)) ++p;
    const char* b = p;
    while (p < e && !is_blank(*p)) ++p;
    return std::string_view(b, static_cast<std::size_t>(p - b));
  };
  const std::string_view name = token();
  const std::string_view counts = token();
  if (name.empty() || counts.empty())
    fail_at(file_, line_, "a 't' tag needs a name and NINT/NFLOAT counts");
  // NINT/NFLOAT[/NSTRING]
  std::int64_t n[3] = {0, 0, 0};
  int parts = 0;
  const char* c = counts.data();
  const char* ce = c + counts.size();
  while (c < ce && parts < 3) {
    const char* q = parse_int(c, ce, n[parts]);
    if (q == nullptr || n[parts] < 0 || n[parts] > 1 << 24 || (q < ce && *q != '/'))
      fail_at(file_, line_,
              "cannot parse tag counts '" + std::string(counts) + "' (expected NINT/NFLOAT)");
    ++parts;
    c = q < ce ? q + 1 : q;
  }
  if (parts < 2 || c < ce)
    fail_at(file_, line_,
            "cannot parse tag counts '" + std::string(counts) + "' (expected NINT/NFLOAT)");
  const bool crease = name == "crease", corner = name == "corner";
  if (!crease && !corner) {
    ++unsupported_["t " + std::string(name.substr(0, 32))];
    return;
  }
  std::vector<std::uint32_t> ints;
  for (std::int64_t i = 0; i < n[0]; ++i) {
    const std::string_view t = token();
    std::int64_t v = 0;
    const char* q = t.empty() ? nullptr : parse_int(t.data(), t.data() + t.size(), v);
    if (q != t.data() + t.size() || t.empty())
      fail_at(file_, line_,
              "tag '" + std::string(name) + "' expects " + std::to_string(n[0]) +
                  " vertex indices, found '" + std::string(t) + "'");
    if (v < 0 || v > static_cast<std::int64_t>(std::numeric_limits<std::uint32_t>::max() - 1))
      fail_at(file_, line_,
              "tag '" + std::string(name) + "' vertex index " + std::to_string(v) +
                  " is out of range (0-based indices)");
    ints.push_back(static_cast<std::uint32_t>(v));
  }
  std::vector<double> floats;
  for (std::int64_t i = 0; i < n[1]; ++i) {
    const std::string_view t = token();
    double v = 0;
    const char* q = t.empty() ? nullptr : parse_double(t.data(), t.data() + t.size(), v);
    if (q != t.data() + t.size() || t.empty())
      fail_at(file_, line_,
              "tag '" + std::string(name) + "' expects " + std::to_string(n[1]) +
                  " sharpness values, found '" + std::string(t) + "'");
    if (!std::isfinite(v) || v < 0)
      fail_at(file_, line_,
              "tag '" + std::string(name) + "' sharpness " + std::string(t) +
                  " must be finite and >= 0");
    floats.push_back(v);
  }
  const std::size_t items = crease ? ints.size() / 2 : ints.size();
  if ((crease && ints.size() % 2 != 0) || items == 0)
    fail_at(file_, line_,
            crease ? "a 't crease' tag needs vertex index pairs (NINT even, > 0)"
                   : "a 't corner' tag needs at least one vertex index");
  if (floats.size() != 1 && floats.size() != items)
    fail_at(file_, line_,
            "tag '" + std::string(name) + "' needs one sharpness, or one per " +
                (crease ? "edge" : "vertex") + ", found " + std::to_string(floats.size()));
  check_count(creases_.size() + corners_.size() + items, "tags");
  for (std::size_t i = 0; i < items; ++i) {
    const double s = floats.size() == 1 ? floats[0] : floats[i];
    if (crease) {
      if (ints[2 * i] == ints[2 * i + 1])
        fail_at(file_, line_,
                "a 't crease' edge joins vertex " + std::to_string(ints[2 * i]) + " to itself");
      creases_.push_back({ints[2 * i], ints[2 * i + 1], s});
      crease_lines_.push_back(line_);
    } else {
      corners_.push_back({ints[i], s});
      corner_lines_.push_back(line_);
    }
  }
  // string arguments (none for crease / corner) are ignored
}

void ObjParser::statement(const char* b, const char* e) {
  while (b < e && is_blank(*b)) ++b;
  while (e > b && is_space(e[-1])) --e;
  if (b == e) return;
  if (*b == '#') {
    if (!seen_statement_ && comments_.size() < 64) {
      const char* c = b + 1;
      if (c < e && *c == ' ') ++c;
      comments_.emplace_back(c, e);
    }
    return;
  }
  seen_statement_ = true;
  const char* k = b;
  while (k < e && !is_blank(*k)) ++k;
  const std::string_view key(b, static_cast<std::size_t>(k - b));
  const char* rest = k;
  auto rest_string = [&]() {
    const char* r = rest;
    while (r < e && is_blank(*r)) ++r;
    return std::string(r, e);
  };
  if (key == "v") {
    parse_vertex(rest, e);
  } else if (key == "vt") {
    double v[3];
    const int n = numbers(rest, e, v, 3, "vt");
    if (n < 1) fail_at(file_, line_, "a 'vt' line needs at least 1 coordinate");
    check_count(nvt_ + 1, "texture coordinates");
    uv_.insert(uv_.end(), {v[0], n >= 2 ? v[1] : 0.0});
    ++nvt_;
  } else if (key == "vn") {
    double v[3];
    const int n = numbers(rest, e, v, 3, "vn");
    if (n != 3) fail_at(file_, line_, "a 'vn' line needs 3 components, found " + std::to_string(n));
    check_count(nvn_ + 1, "normals");
    nrm_.insert(nrm_.end(), {v[0], v[1], v[2]});
    ++nvn_;
  } else if (key == "f" || key == "fo") {
    parse_face(rest, e);
  } else if (key == "usemtl") {
    std::string name = rest_string();
    auto it = std::find(materials_.begin(), materials_.end(), name);
    int m;
    if (it == materials_.end()) {
      materials_.push_back(name);
      m = static_cast<int>(materials_.size() - 1);
    } else {
      m = static_cast<int>(it - materials_.begin());
    }
    current_ = find_group(m);
  } else if (key == "mtllib") {
    mtllibs_.push_back(rest_string());
  } else if (key == "o") {
    object_names_.push_back(rest_string());
  } else if (key == "g" || key == "s" || key == "mg" || key == "lod" || key == "usemap" ||
             key == "maplib" || key == "shadow_obj" || key == "trace_obj") {
    // grouping / smoothing / display attributes: no geometry
  } else if (key == "t") {
    parse_tag(rest, e);
  } else if (key == "l") {
    ++skipped_lines_;
  } else if (key == "p") {
    ++skipped_points_;
  } else {
    ++unsupported_[std::string(key.substr(0, 16))];
  }
}

Scene ObjParser::parse(const std::string& bytes) {
  const char* p = bytes.data();
  const char* end = p + bytes.size();
  std::string joined;
  while (p < end) {
    ++line_;
    const char* eol =
        static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
    if (eol == nullptr) eol = end;
    // A backslash at the end of a line continues the statement on the next one.
    const char* t = eol;
    while (t > p && is_space(t[-1])) --t;
    if (t > p && t[-1] == '\\') {
      const std::size_t first_line = line_;
      joined.assign(p, t - 1);
      const char* q = eol < end ? eol + 1 : end;
      while (q < end) {
        ++line_;
        const char* qe =
            static_cast<const char*>(std::memchr(q, '\n', static_cast<std::size_t>(end - q)));
        if (qe == nullptr) qe = end;
        const char* qt = qe;
        while (qt > q && is_space(qt[-1])) --qt;
        const bool more = qt > q && qt[-1] == '\\';
        joined.push_back(' ');
        joined.append(q, more ? qt - 1 : qe);
        q = qe < end ? qe + 1 : end;
        if (!more) break;
      }
      const std::size_t last_line = line_;
      line_ = first_line;
      statement(joined.data(), joined.data() + joined.size());
      line_ = last_line;
      p = q;
      continue;
    }
    statement(p, eol);
    p = eol < end ? eol + 1 : end;
  }
  return build();
}

std::shared_ptr<MeshFileSource> ObjParser::source_document() {
  auto doc = std::make_shared<MeshFileSource>();
  doc->format = FileFormat::obj;
  doc->comments = std::move(comments_);
  doc->obj_mtllibs = mtllibs_;
  doc->materials = materials_;
  doc->obj_v_count = nv_;
  doc->obj_vt_count = nvt_;
  doc->obj_vn_count = nvn_;
  doc->obj_color_components = col_.empty() ? 0 : color_components_;
  for (std::size_t i = 0; i < creases_.size(); ++i)
    if (std::max(creases_[i].a, creases_[i].b) >= nv_)
      fail_at(file_, crease_lines_[i],
              "'t crease' names vertex " + std::to_string(std::max(creases_[i].a, creases_[i].b)) +
                  " but the file has " + std::to_string(nv_) + " vertices (0-based indices)");
  for (std::size_t i = 0; i < corners_.size(); ++i)
    if (corners_[i].v >= nv_)
      fail_at(file_, corner_lines_[i],
              "'t corner' names vertex " + std::to_string(corners_[i].v) + " but the file has " +
                  std::to_string(nv_) + " vertices (0-based indices)");
  doc->obj_creases = std::move(creases_);
  doc->obj_corners = std::move(corners_);
  return doc;
}

AttributeStream ObjParser::color_stream(const std::vector<double>& c4) const {
  const int ncol = col_.empty() ? 0 : color_components_;
  AttributeStream s = make_stream("COLOR_0", ncol, {});
  const std::size_t n = c4.size() / 4;
  s.values.reserve(n * static_cast<std::size_t>(ncol));
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < ncol; ++k) s.values.push_back(c4[i * 4 + static_cast<std::size_t>(k)]);
  return s;
}

void ObjParser::build_single_primitive(Mesh& mesh) {
  const int ncol = col_.empty() ? 0 : color_components_;
  Primitive prim;
  prim.attributes.push_back(make_stream("POSITION", 3, std::move(pos_)));
  if (ncol) prim.attributes.push_back(color_stream(col_));
  const Group* g = nullptr;
  for (const Group& gg : groups_)
    if (!gg.sizes.empty()) g = &gg;
  if (g) {
    prim.indices.reserve(g->corners.size());
    for (const Corner& c : g->corners) prim.indices.push_back(c.v);
    if (!g->triangles_only) prim.face_sizes = g->sizes;
    prim.material = g->material;
  } else {
    prim.mode = PrimitiveMode::points;
    prim.source_indexed = false;
  }
  prim.source_primitive = 0;
  mesh.primitives.push_back(std::move(prim));
}

void ObjParser::build_group_primitive(const Group& g, Mesh& mesh, MeshFileSource& doc, Scene& scene,
                                      std::vector<char>& referenced) {
  const int ncol = col_.empty() ? 0 : color_components_;
  const bool uv = g.with_vt == g.corners.size();
  const bool nrm = g.with_vn == g.corners.size();
  const std::string pname =
      "primitive " + std::to_string(mesh.primitives.size()) +
      (g.material >= 0 ? " (material '" + materials_[static_cast<std::size_t>(g.material)] + "')"
                       : "");
  if (g.with_vt > 0 && !uv)
    scene.warnings.push_back(
        file_ + ": " + pname +
        ": only some corners have texture coordinates; texture coordinates dropped");
  if (g.with_vn > 0 && !nrm)
    scene.warnings.push_back(file_ + ": " + pname +
                             ": only some corners have normals; normals dropped");
  MeshFileSource::ObjVertexSource src;
  Primitive prim;
  prim.indices.reserve(g.corners.size());
  CornerMap map(g.corners.size());
  for (const Corner& c0 : g.corners) {
    const Corner c{c0.v, uv ? c0.vt : no_index, nrm ? c0.vn : no_index};
    bool inserted = false;
    const std::uint32_t id = map.get(c, static_cast<std::uint32_t>(src.v.size()), inserted);
    if (inserted) {
      src.v.push_back(c.v);
      src.vt.push_back(c.vt);
      src.vn.push_back(c.vn);
    }
    prim.indices.push_back(id);
  }
  const std::size_t n = src.v.size();
  std::vector<double> p(n * 3);
  for (std::size_t i = 0; i < n; ++i) {
    std::memcpy(&p[i * 3], &pos_[src.v[i] * 3], 3 * sizeof(double));
    referenced[src.v[i]] = 1;
  }
  prim.attributes.push_back(make_stream("POSITION", 3, std::move(p)));
  if (nrm) {
    std::vector<double> v(n * 3);
    for (std::size_t i = 0; i < n; ++i)
      std::memcpy(&v[i * 3], &nrm_[src.vn[i] * 3], 3 * sizeof(double));
    prim.attributes.push_back(make_stream("NORMAL", 3, std::move(v)));
  }
  if (uv) {
    std::vector<double> v(n * 2);
    for (std::size_t i = 0; i < n; ++i) {
      v[i * 2] = uv_[src.vt[i] * 2];
      v[i * 2 + 1] = 1.0 - uv_[src.vt[i] * 2 + 1];
    }
    prim.attributes.push_back(make_stream("TEXCOORD_0", 2, std::move(v)));
  }
  if (ncol) {
    std::vector<double> c4(n * 4);
    for (std::size_t i = 0; i < n; ++i)
      std::memcpy(&c4[i * 4], &col_[src.v[i] * 4], 4 * sizeof(double));
    prim.attributes.push_back(color_stream(c4));
  }
  if (!g.triangles_only) prim.face_sizes = g.sizes;
  prim.material = g.material;
  prim.source_primitive = static_cast<int>(mesh.primitives.size());
  doc.obj_vertices.push_back(std::move(src));
  mesh.primitives.push_back(std::move(prim));
}

void ObjParser::build_split_primitives(Mesh& mesh, MeshFileSource& doc, Scene& scene) {
  const int ncol = col_.empty() ? 0 : color_components_;
  std::vector<char> referenced(nv_, 0);
  for (const Group& g : groups_)
    if (!g.sizes.empty()) build_group_primitive(g, mesh, doc, scene, referenced);
  for (std::size_t i = 0; i < nv_; ++i) {
    if (referenced[i]) continue;
    MeshFileSource::ObjLooseVertex lv;
    lv.index = static_cast<std::uint32_t>(i);
    lv.position = {pos_[i * 3], pos_[i * 3 + 1], pos_[i * 3 + 2]};
    if (ncol) lv.color = {col_[i * 4], col_[i * 4 + 1], col_[i * 4 + 2], col_[i * 4 + 3]};
    doc.obj_unreferenced.push_back(lv);
  }
  if (!doc.obj_unreferenced.empty())
    scene.warnings.push_back(file_ + ": " + std::to_string(doc.obj_unreferenced.size()) +
                             " vertices are used by no face (kept only when writing OBJ)");
}

void ObjParser::add_skip_warnings(Scene& scene) const {
  if (!has_col_.empty() && std::find(has_col_.begin(), has_col_.end(), 0) != has_col_.end())
    scene.warnings.push_back(file_ + ": only some 'v' lines have colours; the others are white");
  if (skipped_lines_)
    scene.warnings.push_back(file_ + ": " + std::to_string(skipped_lines_) +
                             " line elements ('l') skipped");
  if (skipped_points_)
    scene.warnings.push_back(file_ + ": " + std::to_string(skipped_points_) +
                             " point elements ('p') skipped");
  if (short_faces_)
    scene.warnings.push_back(file_ + ": " + std::to_string(short_faces_) +
                             " faces with fewer than 3 corners skipped");
  for (const auto& [key, n] : unsupported_)
    scene.warnings.push_back(file_ + ": " + std::to_string(n) + " unsupported '" + key +
                             "' statements skipped");
  if (object_names_.size() > 1)
    scene.warnings.push_back(file_ + ": " + std::to_string(object_names_.size()) +
                             " objects ('o') read as one mesh");
}

Scene ObjParser::build() {
  if (nv_ == 0) fail(file_, "no vertices");
  Scene scene;
  std::shared_ptr<MeshFileSource> doc = source_document();
  Mesh mesh;
  mesh.name = object_names_.size() == 1 && !object_names_[0].empty() ? object_names_[0]
                                                                     : mesh_name_from_path(file_);
  mesh.source_mesh = 0;
  bool any_vt_vn = false;
  for (const Group& g : groups_) any_vt_vn = any_vt_vn || g.with_vt > 0 || g.with_vn > 0;
  std::size_t nonempty = 0;
  for (const Group& g : groups_) nonempty += g.sizes.empty() ? 0 : 1;
  if (nonempty <= 1 && !any_vt_vn)
    build_single_primitive(mesh);  // vertex i is v line i: one primitive over all vertices
  else
    build_split_primitives(mesh, *doc, scene);
  add_skip_warnings(scene);
  scene.meshes.push_back(std::move(mesh));
  attach_source(scene, std::move(doc));
  return scene;
}

// ------------------------------------------------------------------ writer

std::string material_name(const MeshFileSource* doc, int material) {
  if (doc && material >= 0 && static_cast<std::size_t>(material) < doc->materials.size())
    return doc->materials[static_cast<std::size_t>(material)];
  return "material_" + std::to_string(material);
}

void write_corner(OutBuffer& out, std::uint64_t v, std::uint64_t vt, std::uint64_t vn, bool has_vt,
                  bool has_vn) {
  out.uint(v + 1);
  if (has_vt || has_vn) {
    out.put('/');
    if (has_vt) out.uint(vt + 1);
    if (has_vn) {
      out.put('/');
      out.uint(vn + 1);
    }
  }
}

/// File-line indices of one part's vertices (v, vt, vn), filled by the layout.
struct PartLines {
  std::vector<std::uint32_t> v, vt, vn;
  bool has_vt = false, has_vn = false;
};

bool bits_equal(const double* a, const double* b, int n) {
  return std::memcmp(a, b, static_cast<std::size_t>(n) * sizeof(double)) == 0;
}

/// Assigns file lines for values keyed by an original line index: the first
/// vertex that claims a line gives it its value; a later vertex with a different
/// value gets a new line appended at the end.
class LineTable {
 public:
  LineTable(std::size_t count, int components)
      : comps_(components), values_(count * static_cast<std::size_t>(components)), set_(count, 0) {}
  std::uint32_t claim(std::uint32_t line, const double* value) {
    const std::size_t c = static_cast<std::size_t>(comps_);
    if (line != no_index && line < set_.size()) {
      if (!set_[line]) {
        std::memcpy(&values_[line * c], value, c * sizeof(double));
        set_[line] = 1;
        return line;
      }
      if (bits_equal(&values_[line * c], value, comps_)) return line;
    }
    values_.insert(values_.end(), value, value + c);
    set_.push_back(1);
    return static_cast<std::uint32_t>(set_.size() - 1);
  }
  void preset(std::uint32_t line, const double* value) {
    const std::size_t c = static_cast<std::size_t>(comps_);
    if (line < set_.size() && !set_[line]) {
      std::memcpy(&values_[line * c], value, c * sizeof(double));
      set_[line] = 1;
    }
  }
  [[nodiscard]] std::size_t size() const { return set_.size(); }
  [[nodiscard]] const double* value(std::size_t i) const {
    return &values_[i * static_cast<std::size_t>(comps_)];
  }

 private:
  int comps_;
  std::vector<double> values_;
  std::vector<char> set_;
};

/// The comment lines (the source's, or fairmesh's own) and the mtllib lines.
void write_obj_header(OutBuffer& out, const MeshFileSource* doc) {
  if (doc && !doc->comments.empty()) {
    for (const std::string& c : doc->comments) {
      out.put("# ");
      out.put(c);
      out.put('\n');
    }
  } else {
    out.put("# written by fairmesh ");
    out.put(version_string);
    out.put('\n');
  }
  if (doc)
    for (const std::string& lib : doc->obj_mtllibs) {
      out.put("mtllib ");
      out.put(lib);
      out.put('\n');
    }
}

/// Whether the source map describes the parts exactly.
bool source_map_fits(const Scene& scene, const WriterInput& in, const MeshFileSource* doc) {
  if (!(doc && !doc->obj_vertices.empty() && scene.meshes.size() == 1)) return false;
  for (const auto& part : in.parts) {
    const int sp = part.primitive->source_primitive;
    if (sp < 0 || static_cast<std::size_t>(sp) >= doc->obj_vertices.size() ||
        doc->obj_vertices[static_cast<std::size_t>(sp)].v.size() != part.primitive->vertex_count())
      return false;
  }
  return true;
}

/// The v, vt and vn lines of the file and, per part, the line of each vertex.
struct ObjLines {
  std::vector<PartLines> parts;
  LineTable v, vt, vn;
  ObjLines(std::size_t nparts, const MeshFileSource* doc, bool use_map)
      : parts(nparts),
        v(use_map ? doc->obj_v_count : 0, 3 + 4),
        vt(use_map ? doc->obj_vt_count : 0, 2),
        vn(use_map ? doc->obj_vn_count : 0, 3) {}
};

/// Lays out the lines: with the source map, every vertex keeps its source line where
/// its value still fits (unreferenced source vertices keep theirs too).
ObjLines layout_obj_lines(const WriterInput& in, const MeshFileSource* doc, bool use_map) {
  ObjLines l(in.parts.size(), doc, use_map);
  if (use_map)
    for (const auto& lv : doc->obj_unreferenced) {
      double v[7] = {lv.position[0], lv.position[1], lv.position[2], lv.color[0],
                     lv.color[1],    lv.color[2],    lv.color[3]};
      l.v.preset(lv.index, v);
    }
  for (std::size_t k = 0; k < in.parts.size(); ++k) {
    const Primitive& prim = *in.parts[k].primitive;
    const AttributeStream* pos = prim.find("POSITION");
    const AttributeStream* uv = prim.find("TEXCOORD_0");
    const AttributeStream* nrm = prim.find("NORMAL");
    const AttributeStream* col = in.colors ? prim.find("COLOR_0") : nullptr;
    PartLines& pl = l.parts[k];
    pl.has_vt = uv && uv->components == 2 && prim.mode == PrimitiveMode::triangles;
    pl.has_vn = nrm && nrm->components == 3 && prim.mode == PrimitiveMode::triangles;
    const std::size_t n = prim.vertex_count();
    const MeshFileSource::ObjVertexSource* src =
        use_map ? &doc->obj_vertices[static_cast<std::size_t>(prim.source_primitive)] : nullptr;
    pl.v.resize(n);
    if (pl.has_vt) pl.vt.resize(n);
    if (pl.has_vn) pl.vn.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      double v[7] = {pos->at(i, 0), pos->at(i, 1), pos->at(i, 2), 1, 1, 1, 1};
      if (col)
        for (int c = 0; c < col->components; ++c) v[3 + c] = col->at(i, c);
      pl.v[i] = l.v.claim(src ? src->v[i] : no_index, v);
      if (pl.has_vt) {
        const double t[2] = {uv->at(i, 0), 1.0 - uv->at(i, 1)};
        pl.vt[i] = l.vt.claim(src ? src->vt[i] : no_index, t);
      }
      if (pl.has_vn) {
        const double t[3] = {nrm->at(i, 0), nrm->at(i, 1), nrm->at(i, 2)};
        pl.vn[i] = l.vn.claim(src ? src->vn[i] : no_index, t);
      }
    }
  }
  return l;
}

/// The v (with colors), vt and vn lines.
void write_vertex_lines(OutBuffer& out, const ObjLines& l, bool colors, int ncol) {
  for (std::size_t i = 0; i < l.v.size(); ++i) {
    const double* v = l.v.value(i);
    out.put("v ");
    out.num(v[0]);
    out.put(' ');
    out.num(v[1]);
    out.put(' ');
    out.num(v[2]);
    if (colors)
      for (int c = 0; c < ncol; ++c) {
        out.put(' ');
        out.num(v[3 + c]);
      }
    out.put('\n');
  }
  for (std::size_t i = 0; i < l.vt.size(); ++i) {
    const double* t = l.vt.value(i);
    out.put("vt ");
    out.num15(t[0]);
    out.put(' ');
    out.num15(t[1]);
    out.put('\n');
  }
  for (std::size_t i = 0; i < l.vn.size(); ++i) {
    const double* t = l.vn.value(i);
    out.put("vn ");
    out.num(t[0]);
    out.put(' ');
    out.num(t[1]);
    out.put(' ');
    out.num(t[2]);
    out.put('\n');
  }
}

/// Faces: per mesh, parts without a material first (OBJ cannot unset a material);
/// an o line per named mesh, usemtl where the material changes.
void write_face_lines(OutBuffer& out, const WriterInput& in, const MeshFileSource* doc,
                      const std::vector<PartLines>& lines) {
  const Mesh* last_mesh = nullptr;
  std::vector<std::size_t> order(in.parts.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    if (in.parts[a].mesh_index != in.parts[b].mesh_index)
      return in.parts[a].mesh_index < in.parts[b].mesh_index;
    return (in.parts[a].primitive->material >= 0) < (in.parts[b].primitive->material >= 0);
  });
  int last_material = -2;
  for (std::size_t k : order) {
    const auto& part = in.parts[k];
    const Primitive& prim = *part.primitive;
    if (part.mesh != last_mesh) {
      if (!part.mesh->name.empty()) {
        out.put("o ");
        out.put(part.mesh->name);
        out.put('\n');
      }
      last_mesh = part.mesh;
    }
    if (prim.mode != PrimitiveMode::triangles) continue;
    if (prim.material >= 0 && prim.material != last_material) {
      out.put("usemtl ");
      out.put(material_name(doc, prim.material));
      out.put('\n');
      last_material = prim.material;
    }
    const PartLines& pl = lines[k];
    std::size_t c = 0;
    const std::size_t nf = prim.face_count();
    for (std::size_t f = 0; f < nf; ++f) {
      const std::uint32_t s = face_size(prim, f);
      out.put('f');
      for (std::uint32_t j = 0; j < s; ++j, ++c) {
        const std::uint32_t i = prim.indices[c];
        out.put(' ');
        write_corner(out, pl.v[i], pl.has_vt ? pl.vt[i] : 0, pl.has_vn ? pl.vn[i] : 0, pl.has_vt,
                     pl.has_vn);
      }
      out.put('\n');
    }
  }
}

/// The written edges of the triangle parts as sorted (min v line << 32 | max v line) keys.
std::vector<std::uint64_t> written_edges(const WriterInput& in,
                                         const std::vector<PartLines>& lines) {
  std::vector<std::uint64_t> edges;
  for (std::size_t k = 0; k < in.parts.size(); ++k) {
    const Primitive& prim = *in.parts[k].primitive;
    if (prim.mode != PrimitiveMode::triangles) continue;
    std::size_t c = 0;
    for (std::size_t f = 0, nf = prim.face_count(); f < nf; ++f) {
      const std::uint32_t n = face_size(prim, f);
      for (std::uint32_t j = 0; j < n; ++j) {
        std::uint64_t a = lines[k].v[prim.indices[c + j]];
        std::uint64_t b = lines[k].v[prim.indices[c + (j + 1) % n]];
        if (a > b) std::swap(a, b);
        edges.push_back(a << 32 | b);
      }
      c += n;
    }
  }
  std::sort(edges.begin(), edges.end());
  return edges;
}

/// Subdivision tags, while the vertices are still the file's (v line i is the
/// line the tag names) and only for edges the written faces still have.
void write_subdivision_tags(OutBuffer& out, const Scene& scene, const WriterInput& in,
                            const MeshFileSource* doc, bool use_map, const ObjLines& l) {
  const bool same_vertices =
      use_map || (doc && doc->obj_vertices.empty() && scene.meshes.size() == 1 &&
                  in.parts.size() == 1 && in.parts[0].primitive->source_primitive == 0 &&
                  in.parts[0].primitive->vertex_count() == doc->obj_v_count);
  if (!(doc && same_vertices && (!doc->obj_creases.empty() || !doc->obj_corners.empty()))) return;
  const std::vector<std::uint64_t> edges = written_edges(in, l.parts);
  for (const auto& t : doc->obj_creases) {
    const std::uint64_t a = std::min(t.a, t.b), b = std::max(t.a, t.b);
    if (!std::binary_search(edges.begin(), edges.end(), a << 32 | b)) continue;
    out.put("t crease 2/1 ");
    out.uint(t.a);
    out.put(' ');
    out.uint(t.b);
    out.put(' ');
    out.num(t.sharpness);
    out.put('\n');
  }
  for (const auto& t : doc->obj_corners) {
    if (t.v >= l.v.size()) continue;
    out.put("t corner 1/1 ");
    out.uint(t.v);
    out.put(' ');
    out.num(t.sharpness);
    out.put('\n');
  }
}

}  // namespace

Scene read_obj(const std::string& file, const std::string& bytes, const ReadOptions& options) {
  ObjParser parser(file, options);
  return parser.parse(bytes);
}

std::string write_obj(const Scene& scene, const WriterInput& in, const WriteOptions& /*options*/) {
  const MeshFileSource* doc = mesh_file_source(scene);
  if (doc && doc->format != FileFormat::obj) doc = nullptr;
  OutBuffer out;
  out.data.reserve(in.vertex_count * 40 + in.face_count * 30 + 256);
  write_obj_header(out, doc);
  const bool use_map = source_map_fits(scene, in, doc);
  const ObjLines lines = layout_obj_lines(in, doc, use_map);
  write_vertex_lines(out, lines, in.colors, in.color_components);
  write_face_lines(out, in, doc, lines.parts);
  write_subdivision_tags(out, scene, in, doc, use_map, lines);
  return std::move(out.data);
}

}  // namespace fairmesh::detail
