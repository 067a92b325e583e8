// Object File Format (Geomview OFF) reader and writer.
//
// Header keyword [ST][C][N]OFF (counts may follow on the same line), '#'
// comments anywhere, polygons of any size. Vertex lines: x y z [nx ny nz]
// [r g b [a]] [s t]; colours given as integers 0..255 are recognised (any value
// above 1 in the file) and normalised. Per-face colours are ignored. 4OFF, nOFF
// and binary OFF are refused with a clear message.

#include <algorithm>
#include <memory>

#include "io/meshfile/meshfile_internal.hpp"

namespace fairmesh::detail {

namespace {

/// What the header declares: the optional parts of a vertex line and the counts.
struct OffHeader {
  bool st = false, c = false, n = false;
  std::size_t vertices = 0, faces = 0;
};

/// Reads the header keyword [ST][C][N]OFF and the counts; checks them against the
/// limit and the bytes that follow.
OffHeader read_off_header(TextTokens& tok, const std::string& file, const ReadOptions& options) {
  const std::string_view header = tok.token();
  if (header.empty()) fail(file, "empty file (no OFF header)");
  OffHeader h;
  {
    std::string_view k = header;
    if (k.substr(0, 2) == "ST") {
      h.st = true;
      k.remove_prefix(2);
    }
    if (!k.empty() && k[0] == 'C') {
      h.c = true;
      k.remove_prefix(1);
    }
    if (!k.empty() && k[0] == 'N') {
      h.n = true;
      k.remove_prefix(1);
    }
    if (!k.empty() && (k[0] == '4' || k[0] == 'n'))
      fail_at(file, tok.line(),
              "'" + std::string(header) + "': only 3-dimensional OFF is supported");
    if (k != "OFF")
      fail_at(file, tok.line(),
              "not an OFF file (the header is '" + std::string(header.substr(0, 32)) + "')");
  }
  if (tok.more_on_line() && tok.peek() == "BINARY")
    fail_at(file, tok.line(), "binary OFF is not supported");
  const std::int64_t nv = tok.integer("the vertex count");
  const std::int64_t nf = tok.integer("the face count");
  tok.integer("the edge count");
  if (nv < 0 || nf < 0) fail_at(file, tok.line(), "negative counts in the header");
  if (static_cast<std::uint64_t>(nv) > options.max_elements ||
      static_cast<std::uint64_t>(nf) > options.max_elements)
    fail_at(file, tok.line(),
            "the header claims " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
                " faces, more than the limit of " + std::to_string(options.max_elements) +
                " (ReadOptions::max_elements)");
  if (nv == 0) fail(file, "no vertices");
  const auto remaining = static_cast<std::uint64_t>(tok.end() - tok.pos());
  // A vertex needs at least 6 bytes ("0 0 0\n"), a face 8 ("3 0 1 2\n").
  if (static_cast<std::uint64_t>(nv) > remaining / 6 + 1 ||
      static_cast<std::uint64_t>(nf) > remaining / 8 + 1)
    fail(file, "truncated: the header declares " + std::to_string(nv) + " vertices and " +
                   std::to_string(nf) + " faces but only " + std::to_string(remaining) +
                   " bytes follow");
  h.vertices = static_cast<std::size_t>(nv);
  h.faces = static_cast<std::size_t>(nf);
  return h;
}

/// The vertex lines' values; colours as read (NaN where the file gives none).
struct OffVertices {
  std::vector<double> pos, nrm, col, uv;
  int color_components = 3;
  bool color_bytes = false;  // a colour value above 1: 0..255 integers
  std::size_t colorless = 0;
};

OffVertices read_off_vertices(TextTokens& tok, const std::string& file, const OffHeader& h) {
  const std::size_t V = h.vertices;
  const bool st = h.st, c = h.c, n = h.n;
  OffVertices v;
  v.pos.resize(V * 3);
  v.nrm.resize(n ? V * 3 : 0);
  v.col.resize(c ? V * 4 : 0);
  v.uv.resize(st ? V * 2 : 0);
  // NaN marks a colour value the file does not give (values read are finite).
  const double absent = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < V; ++i) {
    if (!tok.skip_ws())
      fail(file, "truncated: the header declares " + std::to_string(V) +
                     " vertices but the file ends after " + std::to_string(i));
    for (int k = 0; k < 3; ++k)
      v.pos[i * 3 + static_cast<std::size_t>(k)] = tok.number("a vertex coordinate");
    if (n)
      for (int k = 0; k < 3; ++k)
        v.nrm[i * 3 + static_cast<std::size_t>(k)] = tok.number("a normal component");
    if (!(c || st)) {
      tok.skip_line();
      continue;
    }
    double rest[6];
    int m = 0;
    while (tok.more_on_line()) {
      if (m == 6) fail_at(file, tok.line(), "too many values on vertex line " + std::to_string(i));
      rest[m++] = tok.number("a vertex value");
    }
    int cc = m - (st ? 2 : 0);
    if (cc < 0 || (c && cc != 3 && cc != 4 && cc != 1 && cc != 0) || (!c && cc != 0))
      fail_at(file, tok.line(), "vertex " + std::to_string(i) + ": unexpected number of values");
    if (c) {
      double* out = &v.col[i * 4];
      if (cc >= 3) {
        for (int k = 0; k < cc; ++k) out[k] = rest[k];
        if (cc == 3) out[3] = absent;  // no alpha: opaque
        if (cc == 4) v.color_components = 4;
        for (int k = 0; k < cc; ++k) v.color_bytes = v.color_bytes || rest[k] > 1.0;
      } else {
        // no colour, or a colour-map index: white
        out[0] = out[1] = out[2] = out[3] = absent;
        ++v.colorless;
      }
    }
    if (st) {
      v.uv[i * 2] = rest[m - 2];
      v.uv[i * 2 + 1] = 1.0 - rest[m - 1];
    }
  }
  return v;
}

/// The face lines: polygons of 3 or more corners (shorter ones counted and skipped).
struct OffFaces {
  std::vector<std::uint32_t> indices, sizes;
  bool triangles_only = true;
  std::size_t short_faces = 0;
};

OffFaces read_off_faces(TextTokens& tok, const std::string& file, const OffHeader& h) {
  const std::size_t V = h.vertices, F = h.faces;
  OffFaces r;
  r.indices.reserve(F * 3);
  r.sizes.reserve(F);
  for (std::size_t f = 0; f < F; ++f) {
    if (!tok.skip_ws())
      fail(file, "truncated: the header declares " + std::to_string(F) +
                     " faces but the file ends after " + std::to_string(f));
    const std::int64_t k = tok.integer("a face size");
    if (k < 0 || static_cast<std::uint64_t>(k) > V * 4 + 16)
      fail_at(file, tok.line(),
              "face " + std::to_string(f) + ": invalid corner count " + std::to_string(k));
    const std::size_t first = r.indices.size();
    for (std::int64_t j = 0; j < k; ++j) {
      const std::int64_t idx = tok.integer("a vertex index");
      if (idx < 0 || static_cast<std::uint64_t>(idx) >= V)
        fail_at(file, tok.line(),
                "face " + std::to_string(f) + ": vertex index " + std::to_string(idx) +
                    " out of range (" + std::to_string(V) + " vertices)");
      r.indices.push_back(static_cast<std::uint32_t>(idx));
    }
    tok.skip_line();  // per-face colour
    if (k < 3) {
      r.indices.resize(first);
      ++r.short_faces;
      continue;
    }
    if (k != 3) r.triangles_only = false;
    r.sizes.push_back(static_cast<std::uint32_t>(k));
  }
  return r;
}

/// COLOR_0 values: 0..255 colours scaled to 0..1, absent values white (opaque).
std::vector<double> off_colors(const OffVertices& v, std::size_t V) {
  const int color_components = v.color_components;
  const double scale = v.color_bytes ? 1.0 / 255.0 : 1.0;
  std::vector<double> out(V * static_cast<std::size_t>(color_components));
  for (std::size_t i = 0; i < V; ++i) {
    const double* in = &v.col[i * 4];
    for (int k = 0; k < color_components; ++k) {
      const double x = std::isnan(in[k]) ? 1.0 : in[k] * scale;
      out[i * static_cast<std::size_t>(color_components) + static_cast<std::size_t>(k)] = x;
    }
  }
  return out;
}

}  // namespace

Scene read_off(const std::string& file, const std::string& bytes, const ReadOptions& options) {
  TextTokens tok(file, bytes.data(), bytes.data() + bytes.size(), 1, '#');
  const OffHeader h = read_off_header(tok, file, options);
  OffVertices v = read_off_vertices(tok, file, h);
  OffFaces faces = read_off_faces(tok, file, h);
  if (tok.skip_ws())
    fail_at(file, tok.line(),
            "more data than the header declares (counts disagree with the content)");

  Scene scene;
  auto doc = std::make_shared<MeshFileSource>();
  doc->format = FileFormat::off;
  Mesh mesh;
  mesh.name = mesh_name_from_path(file);
  mesh.source_mesh = 0;
  Primitive prim;
  prim.attributes.push_back(make_stream("POSITION", 3, std::move(v.pos)));
  if (h.n) prim.attributes.push_back(make_stream("NORMAL", 3, std::move(v.nrm)));
  if (h.st) prim.attributes.push_back(make_stream("TEXCOORD_0", 2, std::move(v.uv)));
  if (h.c) {
    prim.attributes.push_back(
        make_stream("COLOR_0", v.color_components, off_colors(v, h.vertices)));
    if (v.colorless)
      scene.warnings.push_back(file + ": " + std::to_string(v.colorless) +
                               " vertices without a colour are white");
  }
  set_faces_or_points(prim, std::move(faces.indices), std::move(faces.sizes), faces.triangles_only);
  prim.source_primitive = 0;
  mesh.primitives.push_back(std::move(prim));
  scene.meshes.push_back(std::move(mesh));
  if (faces.short_faces)
    scene.warnings.push_back(file + ": " + std::to_string(faces.short_faces) +
                             " faces with fewer than 3 corners skipped");
  attach_source(scene, std::move(doc));
  return scene;
}

std::string write_off(const Scene& /*scene*/, const WriterInput& in,
                      const WriteOptions& /*options*/) {
  OutBuffer out;
  out.data.reserve(in.vertex_count * 40 + in.face_count * 24 + 64);
  if (in.texcoords) out.put("ST");
  if (in.colors) out.put('C');
  if (in.normals) out.put('N');
  out.put("OFF\n");
  out.uint(in.vertex_count);
  out.put(' ');
  out.uint(in.face_count);
  out.put(" 0\n");
  for (const auto& part : in.parts) {
    const Primitive& prim = *part.primitive;
    const AttributeStream* pos = prim.find("POSITION");
    const AttributeStream* nrm = in.normals ? prim.find("NORMAL") : nullptr;
    const AttributeStream* uv = in.texcoords ? prim.find("TEXCOORD_0") : nullptr;
    const AttributeStream* col = in.colors ? prim.find("COLOR_0") : nullptr;
    const std::size_t nv = pos->count();
    for (std::size_t i = 0; i < nv; ++i) {
      for (int k = 0; k < 3; ++k) {
        if (k) out.put(' ');
        out.num(pos->at(i, k));
      }
      if (nrm)
        for (int k = 0; k < 3; ++k) {
          out.put(' ');
          out.num(nrm->at(i, k));
        }
      if (col)
        for (int k = 0; k < 4; ++k) {
          out.put(' ');
          out.num(k < col->components ? col->at(i, k) : 1.0);
        }
      if (uv) {
        out.put(' ');
        out.num15(uv->at(i, 0));
        out.put(' ');
        out.num15(1.0 - uv->at(i, 1));
      }
      out.put('\n');
    }
  }
  for (const auto& part : in.parts) {
    const Primitive& prim = *part.primitive;
    if (prim.mode != PrimitiveMode::triangles) continue;
    const std::size_t nf = prim.face_count();
    std::size_t c = 0;
    for (std::size_t f = 0; f < nf; ++f) {
      const std::uint32_t s = face_size(prim, f);
      out.uint(s);
      for (std::uint32_t j = 0; j < s; ++j, ++c) {
        out.put(' ');
        out.uint(part.vertex_offset + prim.indices[c]);
      }
      out.put('\n');
    }
  }
  return std::move(out.data);
}

}  // namespace fairmesh::detail
