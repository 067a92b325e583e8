// Collective reading of binary PLY files (ply_ranges.hpp).

#include "ply_ranges.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "fairmesh/core/error.hpp"
#include "fairmesh/io/io.hpp"

namespace fairmesh::mpi {

namespace fs = std::filesystem;

namespace {

constexpr std::uint32_t face_row = 13;  // uchar 3 + three 32-bit indices
constexpr std::size_t max_header = std::size_t{1} << 16;
constexpr std::uint64_t max_elements = std::uint64_t{1} << 30;  // ReadOptions' default

/// Rank r's block [begin, end) of n rows.
std::array<std::uint64_t, 2> block(std::uint64_t n, int size, int r) {
  const std::uint64_t q = n / static_cast<std::uint64_t>(size),
                      rem = n % static_cast<std::uint64_t>(size),
                      ur = static_cast<std::uint64_t>(r);
  const std::uint64_t b = ur * q + std::min(ur, rem);
  return {b, b + q + (ur < rem ? 1 : 0)};
}

/// Size in bytes of a PLY scalar type name, 0 when unknown.
std::uint32_t type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

/// Vertex property names the PLY reader turns into attributes (normals,
/// colours, texture coordinates): files with them take the read_scene path.
bool reader_attribute(const std::string& n) {
  static const char* names[] = {"nx",
                                "ny",
                                "nz",
                                "red",
                                "green",
                                "blue",
                                "alpha",
                                "s",
                                "t",
                                "u",
                                "v",
                                "texture_u",
                                "texture_v",
                                "texture_s",
                                "texture_t",
                                "diffuse_red",
                                "diffuse_green",
                                "diffuse_blue",
                                "diffuse_alpha"};
  return std::find(std::begin(names), std::end(names), n) != std::end(names);
}

/// The header text of `path` up to and including the end_header line, or "".
std::string header_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the file");
  std::string buf(max_header, '\0');
  in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
  buf.resize(static_cast<std::size_t>(in.gcount()));
  const std::size_t at = buf.find("\nend_header");
  if (at == std::string::npos) return "";
  const std::size_t eol = buf.find('\n', at + 1);
  return eol == std::string::npos ? "" : buf.substr(0, eol + 1);
}

/// Parses one header line into the layout; false when the fast path does not apply.
bool parse_line(const std::string& line, int& element, PlyLayout& l) {
  std::istringstream in(line);
  std::string key, a, b, c, d;
  in >> key;
  if (key.empty() || key == "comment" || key == "obj_info") return true;
  if (key == "format") return (in >> a >> b) && a == "binary_little_endian" && b == "1.0";
  if (key == "element") {
    std::uint64_t n = 0;
    if (!(in >> a >> n)) return false;
    if (element == 0 && a == "vertex")
      l.vertices = n;
    else if (element == 1 && a == "face")
      l.faces = n;
    else
      return false;
    ++element;
    return true;
  }
  if (key != "property" || !(in >> a)) return false;
  if (element == 1) {  // the vertex element: scalars only
    if (a == "list" || !(in >> b) || type_size(a) == 0 || reader_attribute(b)) return false;
    const int axis = b == "x" ? 0 : b == "y" ? 1 : b == "z" ? 2 : -1;
    if (axis >= 0) {
      if (a != "float" && a != "float32" && a != "double" && a != "float64") return false;
      l.xyz_offset[axis] = l.vertex_stride;
      l.xyz_double[axis] = type_size(a) == 8;
      l.xyz_found |= 1 << axis;
    }
    l.vertex_stride += type_size(a);
    return true;
  }
  if (element != 2 || a != "list" || l.index_unsigned != 0 || !(in >> b >> c >> d)) return false;
  if ((b != "uchar" && b != "uint8") || (d != "vertex_indices" && d != "vertex_index"))
    return false;
  if (c == "uint" || c == "uint32")
    l.index_unsigned = 2;
  else if (c == "int" || c == "int32")
    l.index_unsigned = 1;  // 1: signed
  else
    return false;
  return true;
}

/// Throws InputError when the file is shorter than the header says (the PLY
/// reader's message); false when it is longer (read_scene reports the rest).
bool check_size(const std::string& path, const PlyLayout& l) {
  const std::uint64_t size = fs::file_size(path);
  const std::uint64_t vbytes = l.vertices * l.vertex_stride, fbytes = l.faces * face_row;
  const std::uint64_t after = size - std::min(size, l.header_bytes);
  auto truncated = [&](const char* e, std::uint64_t need, std::uint64_t have) {
    throw InputError(path + ": truncated: element '" + e + "' needs at least " +
                     std::to_string(need) + " bytes but only " + std::to_string(have) + " remain");
  };
  if (after < vbytes) truncated("vertex", vbytes, after);
  if (after - vbytes < fbytes) truncated("face", fbytes, after - vbytes);
  return after == vbytes + fbytes;
}

void read_range(int fd, const std::string& path, char* to, std::uint64_t bytes,
                std::uint64_t offset) {
  while (bytes > 0) {
    const ssize_t got = pread(fd, to, bytes, static_cast<off_t>(offset));
    if (got <= 0) throw InputError(path + ": read failed at byte " + std::to_string(offset));
    to += got;
    bytes -= static_cast<std::uint64_t>(got);
    offset += static_cast<std::uint64_t>(got);
  }
}

/// An open file descriptor, closed on scope exit.
struct File {
  int fd;
  explicit File(const std::string& path) : fd(open(path.c_str(), O_RDONLY)) {
    if (fd < 0) throw InputError(path + ": cannot open the file");
  }
  ~File() { close(fd); }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
};

void decode_vertices(const std::string& path, const PlyLayout& l, const std::vector<char>& raw,
                     std::uint64_t first, PlyBlock& out) {
  const std::uint64_t n = raw.size() / l.vertex_stride;
  out.positions.resize(static_cast<std::size_t>(3 * n));
  for (std::uint64_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const char* p = raw.data() + i * l.vertex_stride + l.xyz_offset[k];
      double v;
      if (l.xyz_double[k]) {
        std::memcpy(&v, p, 8);
      } else {
        float f;
        std::memcpy(&f, p, 4);
        v = f;
      }
      if (!std::isfinite(v))
        throw InputError(path + ": vertex " + std::to_string(first + i) +
                         ": non-finite coordinate");
      out.positions[static_cast<std::size_t>(3 * i + static_cast<std::uint64_t>(k))] = v;
    }
}

void decode_faces(const std::string& path, const PlyLayout& l, const std::vector<char>& raw,
                  std::uint64_t first, PlyBlock& out) {
  const std::uint64_t n = raw.size() / face_row;
  out.indices.resize(static_cast<std::size_t>(3 * n));
  for (std::uint64_t f = 0; f < n; ++f) {
    const char* p = raw.data() + f * face_row;
    if (static_cast<unsigned char>(p[0]) != 3) {
      out.triangles = false;
      return;
    }
    for (int k = 0; k < 3; ++k) {
      std::uint32_t u;
      std::memcpy(&u, p + 1 + 4 * k, 4);
      const std::int64_t idx =
          l.index_unsigned == 2 ? std::int64_t{u} : std::int64_t{static_cast<std::int32_t>(u)};
      if (idx < 0 || static_cast<std::uint64_t>(idx) >= l.vertices)
        throw InputError(path + ": face " + std::to_string(first + f) + ": vertex index " +
                         std::to_string(idx) + " out of range (" + std::to_string(l.vertices) +
                         " vertices)");
      out.indices[static_cast<std::size_t>(3 * f + static_cast<std::uint64_t>(k))] = u;
    }
  }
}

/// Rank 0's Gatherv of `mine` (counts in elements; fit an int below 2^31).
template <class T>
std::vector<T> gather(const Session& s, const std::vector<T>& mine, MPI_Datatype type) {
  const int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(s.size())), displs(counts.size());
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, s.comm());
  for (std::size_t r = 1; r < counts.size(); ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<T> all(s.root() ? static_cast<std::size_t>(displs.back() + counts.back()) : 0);
  MPI_Gatherv(mine.data(), n, type, all.data(), counts.data(), displs.data(), type, 0, s.comm());
  return all;
}

void replace_all(std::string& s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
}

}  // namespace

PlyLayout read_ply_layout(const std::string& path, std::vector<std::string>& lines) {
  PlyLayout l;
  std::error_code ec;
  if (fs::path(path).extension() != ".ply" || !fs::is_regular_file(path, ec)) return l;
  const std::string text = header_text(path);
  std::istringstream in(text);
  std::string line;
  int element = 0;
  bool ok = std::getline(in, line) && line == "ply";
  for (lines.assign(1, line); ok && std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') return l;
    if (line == "end_header") break;
    ok = parse_line(line, element, l);
    lines.push_back(line);
  }
  if (!ok || element != 2 || l.xyz_found != 7 || l.index_unsigned == 0 || l.vertices == 0 ||
      l.faces == 0 || l.vertices > max_elements || l.faces > max_elements ||
      text.find("\nformat ") == std::string::npos)
    return l;
  l.header_bytes = text.size();
  l.usable = check_size(path, l) ? 1 : 0;
  return l;
}

void share_ply_layout(const Session& s, PlyLayout& l) {
  MPI_Bcast(&l, sizeof(PlyLayout), MPI_BYTE, 0, s.comm());
}

PlyBlock read_ply_block(const Session& s, const std::string& path, const PlyLayout& l) {
  PlyBlock out;
  File file(path);
  const auto [vb, ve] = block(l.vertices, s.size(), s.rank());
  std::vector<char> raw(static_cast<std::size_t>((ve - vb) * l.vertex_stride));
  read_range(file.fd, path, raw.data(), raw.size(), l.header_bytes + vb * l.vertex_stride);
  decode_vertices(path, l, raw, vb, out);
  const auto [fb, fe] = block(l.faces, s.size(), s.rank());
  raw.assign(static_cast<std::size_t>((fe - fb) * face_row), 0);
  read_range(file.fd, path, raw.data(), raw.size(),
             l.header_bytes + l.vertices * l.vertex_stride + fb * face_row);
  decode_faces(path, l, raw, fb, out);
  return out;
}

bool gather_ply_blocks(const Session& s, const PlyLayout& /*layout*/, PlyBlock& b) {
  int mine = b.triangles ? 1 : 0, all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, s.comm());
  if (all == 0) return false;
  std::vector<double> positions = gather(s, b.positions, MPI_DOUBLE);
  std::vector<std::uint32_t> indices = gather(s, b.indices, MPI_UINT32_T);
  b.positions = std::move(positions);
  b.indices = std::move(indices);
  return true;
}

Scene make_ply_scene(const std::string& path, const std::vector<std::string>& lines,
                     const PlyLayout& l, PlyBlock&& all) {
  const fs::path dir = fs::temp_directory_path() / ("fairmesh-mpi-" + std::to_string(getpid()));
  fs::create_directories(dir);
  const fs::path skeleton = dir / fs::path(path).filename();
  {
    std::ofstream out(skeleton, std::ios::binary);
    for (const std::string& line : lines)
      out << (line.rfind("element vertex", 0) == 0 ? "element vertex 3"
              : line.rfind("element face", 0) == 0 ? "element face 1"
                                                   : line)
          << "\n";
    out << "end_header\n" << std::string(3 * l.vertex_stride, '\0');
    const unsigned char face[face_row] = {3, 0, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0};
    out.write(reinterpret_cast<const char*>(face), face_row);
  }
  Scene scene;
  try {
    scene = read_scene(skeleton);
  } catch (...) {
    fs::remove_all(dir);
    throw;
  }
  fs::remove_all(dir);
  scene.source_path = path;
  for (std::string& w : scene.warnings) replace_all(w, skeleton.string(), path);
  Primitive& prim = scene.meshes.at(0).primitives.at(0);
  prim.find("POSITION")->values = std::move(all.positions);
  prim.indices = std::move(all.indices);
  return scene;
}

}  // namespace fairmesh::mpi
