// STL reader and writer (binary and ASCII).
//
// STL has no shared vertices: a file reads as a triangle soup (3 vertices per
// facet, source_indexed = false); welding merges the corners. Binary is told
// from ASCII by the size check 84 + 50 n == file size, so binary files whose
// header begins with "solid" are read correctly. Facet normals are ignored on
// reading (they are often wrong) and computed from the geometry on writing.

#include <algorithm>
#include <cstring>
#include <memory>

#include "geometry/polygon.hpp"
#include "io/meshfile/meshfile_internal.hpp"

namespace fairmesh::detail {

namespace {

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  return true;
}

bool starts_with_solid(const std::string& bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && is_space(bytes[i])) ++i;
  return bytes.size() - i >= 5 && iequals(std::string_view(bytes).substr(i, 5), "solid");
}

/// Text that an ASCII STL could be: no control bytes in the first kilobyte
/// after the 80-byte header, and a "facet" or "endsolid" keyword in it.
bool looks_ascii(const std::string& bytes) {
  const std::size_t n = std::min<std::size_t>(bytes.size(), 1024);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(bytes[i]);
    if (c < 9 || (c > 13 && c < 32) || c > 126) return false;
  }
  const std::string_view head(bytes.data(), n);
  return head.find("facet") != std::string_view::npos ||
         head.find("endsolid") != std::string_view::npos;
}

Scene make_scene(const std::string& file, std::string name, std::vector<double> pos) {
  Scene scene;
  auto doc = std::make_shared<MeshFileSource>();
  doc->format = FileFormat::stl;
  Mesh mesh;
  mesh.name = name.empty() ? mesh_name_from_path(file) : std::move(name);
  mesh.source_mesh = 0;
  Primitive prim;
  const std::size_t nv = pos.size() / 3;
  prim.attributes.push_back(make_stream("POSITION", 3, std::move(pos)));
  prim.indices.resize(nv);
  for (std::size_t i = 0; i < nv; ++i) prim.indices[i] = static_cast<std::uint32_t>(i);
  prim.source_indexed = false;
  prim.source_primitive = 0;
  mesh.primitives.push_back(std::move(prim));
  scene.meshes.push_back(std::move(mesh));
  attach_source(scene, std::move(doc));
  return scene;
}

Scene read_binary(const std::string& file, const std::string& bytes, const ReadOptions& options,
                  std::uint64_t n) {
  if (n > options.max_elements)
    fail(file, "binary STL header claims " + std::to_string(n) +
                   " triangles, more than the limit of " + std::to_string(options.max_elements) +
                   " (ReadOptions::max_elements)");
  if (n == 0) fail(file, "no triangles (binary STL with a count of 0)");
  std::vector<double> pos(static_cast<std::size_t>(n) * 9);
  const char* p = bytes.data() + 84;
  for (std::size_t t = 0; t < n; ++t, p += 50) {
    for (int k = 0; k < 9; ++k) {
      float f;
      std::memcpy(&f, p + 12 + 4 * k, 4);
      if constexpr (std::endian::native == std::endian::big) {
        std::uint32_t u;
        std::memcpy(&u, &f, 4);
        u = __builtin_bswap32(u);
        std::memcpy(&f, &u, 4);
      }
      if (!std::isfinite(f))
        fail(file, "triangle " + std::to_string(t) + ": non-finite coordinate");
      pos[t * 9 + static_cast<std::size_t>(k)] = f;
    }
  }
  // The 80-byte header is free text (often an exporter banner): not a name.
  return make_scene(file, "", std::move(pos));
}

Scene read_ascii(const std::string& file, const std::string& bytes, const ReadOptions& options) {
  TextTokens tok(file, bytes.data(), bytes.data() + bytes.size());
  auto expect = [&](const char* word) {
    const std::string_view t = tok.token();
    if (t.empty()) fail_at(file, tok.line(), std::string("truncated: expected '") + word + "'");
    if (!iequals(t, word))
      fail_at(file, tok.line(),
              std::string("expected '") + word + "', found '" + std::string(t.substr(0, 32)) + "'");
  };
  expect("solid");
  std::string name(tok.rest_of_line());
  std::vector<double> pos;
  std::size_t facets = 0;
  bool ended = false;
  while (true) {
    const std::string_view t = tok.token();
    if (t.empty()) break;
    if (iequals(t, "endsolid")) {
      tok.rest_of_line();
      ended = true;
      if (tok.peek().empty()) break;
      expect("solid");  // another solid follows
      tok.rest_of_line();
      ended = false;
      continue;
    }
    if (!iequals(t, "facet"))
      fail_at(file, tok.line(),
              "expected 'facet' or 'endsolid', found '" + std::string(t.substr(0, 32)) + "'");
    const std::size_t facet_line = tok.line();
    expect("normal");
    for (int k = 0; k < 3; ++k) tok.number("a normal component");
    expect("outer");
    expect("loop");
    const std::size_t first = pos.size();
    int corners = 0;
    while (true) {
      const std::string_view v = tok.token();
      if (v.empty()) fail_at(file, tok.line(), "truncated facet");
      if (iequals(v, "endloop")) break;
      if (!iequals(v, "vertex"))
        fail_at(file, tok.line(),
                "expected 'vertex' or 'endloop', found '" + std::string(v.substr(0, 32)) + "'");
      for (int k = 0; k < 3; ++k) pos.push_back(tok.number("a vertex coordinate"));
      ++corners;
    }
    expect("endfacet");
    if (corners < 3)
      fail_at(file, facet_line, "facet " + std::to_string(facets) + " has fewer than 3 vertices");
    if (corners > 3) {
      // A polygon facet: fan-triangulate it.
      std::vector<double> poly(pos.begin() + static_cast<std::ptrdiff_t>(first), pos.end());
      pos.resize(first);
      const std::vector<std::uint32_t> sizes{static_cast<std::uint32_t>(corners)};
      detail::for_each_fan_triangle(
          sizes, sizes[0], [&](std::size_t, std::size_t a, std::size_t b, std::size_t c) {
            for (std::size_t k : {a, b, c}) {
              const auto at = poly.begin() + static_cast<std::ptrdiff_t>(k * 3);
              pos.insert(pos.end(), at, at + 3);
            }
          });
    }
    ++facets;
    if (facets > options.max_elements)
      fail_at(file, tok.line(),
              "more than " + std::to_string(options.max_elements) +
                  " facets (ReadOptions::max_elements)");
  }
  if (facets == 0) fail(file, "no facets");
  Scene scene = make_scene(file, name, std::move(pos));
  if (!ended) scene.warnings.push_back(file + ": no 'endsolid' at the end (truncated file?)");
  return scene;
}

}  // namespace

Scene read_stl(const std::string& file, const std::string& bytes, const ReadOptions& options) {
  const bool solid = starts_with_solid(bytes);
  if (bytes.size() >= 84) {
    std::uint32_t n;
    std::memcpy(&n, bytes.data() + 80, 4);
    if constexpr (std::endian::native == std::endian::big) n = __builtin_bswap32(n);
    const std::uint64_t expected = 84 + 50ull * n;
    if (expected == bytes.size() && !(solid && looks_ascii(bytes)))
      return read_binary(file, bytes, options, n);
    if (!solid) {
      if (expected > bytes.size())
        fail(file, "truncated binary STL: the header declares " + std::to_string(n) +
                       " triangles (" + std::to_string(expected) + " bytes) but the file has " +
                       std::to_string(bytes.size()) + " bytes");
      Scene scene = read_binary(file, bytes, options, n);
      scene.warnings.push_back(file + ": " + std::to_string(bytes.size() - expected) +
                               " bytes after the last triangle ignored");
      return scene;
    }
  }
  if (!solid) fail(file, "not an STL file (too short for binary STL and not ASCII STL)");
  return read_ascii(file, bytes, options);
}

std::string write_stl(const Scene& /*scene*/, const WriterInput& in, const WriteOptions& options) {
  OutBuffer out;
  const bool binary = options.binary;
  out.data.reserve(binary ? 84 + in.triangle_count * 50 : in.triangle_count * 250 + 64);
  std::string name = in.parts.front().mesh->name;
  for (char& ch : name)
    if (ch == '\n' || ch == '\r') ch = ' ';
  if (binary) {
    std::string header = "fairmesh binary STL";
    header.resize(80, ' ');
    out.put(header);
    out.bin(static_cast<std::uint32_t>(in.triangle_count));
  } else {
    out.put("solid ");
    out.put(name);
    out.put('\n');
  }
  for (const auto& part : in.parts) {
    const Primitive& prim = *part.primitive;
    if (prim.mode != PrimitiveMode::triangles) continue;
    const AttributeStream* pos = prim.find("POSITION");
    const std::size_t nf = prim.face_count();
    std::size_t c = 0;
    for (std::size_t f = 0; f < nf; ++f) {
      const std::uint32_t s = face_size(prim, f);
      for (std::uint32_t j = 1; j + 1 < s; ++j) {
        const std::uint32_t id[3] = {prim.indices[c], prim.indices[c + j], prim.indices[c + j + 1]};
        double p[3][3];
        for (int k = 0; k < 3; ++k)
          for (int d = 0; d < 3; ++d) p[k][d] = pos->at(id[k], d);
        const double a[3] = {p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]};
        const double b[3] = {p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]};
        double nrm[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                         a[0] * b[1] - a[1] * b[0]};
        const double len = std::sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
        for (double& x : nrm) x = len > 0 ? x / len : 0.0;
        if (binary) {
          for (double x : nrm) out.bin(static_cast<float>(x));
          for (auto& q : p)
            for (double x : q) out.bin(static_cast<float>(x));
          out.bin(std::uint16_t{0});
        } else {
          out.put("facet normal ");
          for (int d = 0; d < 3; ++d) {
            if (d) out.put(' ');
            out.num(nrm[d]);
          }
          out.put("\n outer loop\n");
          for (auto& q : p) {
            out.put("  vertex ");
            for (int d = 0; d < 3; ++d) {
              if (d) out.put(' ');
              out.num(q[d]);
            }
            out.put('\n');
          }
          out.put(" endloop\nendfacet\n");
        }
      }
      c += s;
    }
  }
  if (!binary) {
    out.put("endsolid ");
    out.put(name);
    out.put('\n');
  }
  return std::move(out.data);
}

}  // namespace fairmesh::detail
