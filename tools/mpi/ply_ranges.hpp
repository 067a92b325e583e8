#pragma once
// Collective reading of binary PLY files (docs/scale-out.md, "Input"): rank 0
// parses the header and broadcasts the layout, every rank reads its own byte
// range of the vertex block and of the face block (pread), and the blocks are
// gathered on rank 0 into the Scene read_scene() would have returned (the
// later steps, welding and feature detection, need the whole mesh there).
//
// The fast path takes binary_little_endian files with exactly a `vertex`
// element of scalar properties (x, y, z float or double; other properties
// that the PLY reader skips anyway, e.g. `quality`) followed by a `face`
// element with one `uchar` count + `int`/`uint` index list, every face a
// triangle (13-byte rows). Any other file, or a triangle file with a
// non-triangle face, is read by rank 0 with read_scene() as before.

#include <cstdint>
#include <string>
#include <vector>

#include "fairmesh/scene/scene.hpp"
#include "mpi_session.hpp"

namespace fairmesh::mpi {

/// Where a binary PLY file's vertex and face rows are (plain data: broadcast as bytes).
struct PlyLayout {
  std::int32_t usable = 0;  ///< 0: not for the fast path (read_scene instead)
  std::int32_t index_unsigned = 0;
  std::uint64_t header_bytes = 0, vertices = 0, faces = 0;
  std::uint32_t vertex_stride = 0;
  std::uint32_t xyz_offset[3] = {0, 0, 0};
  std::int32_t xyz_double[3] = {0, 0, 0};
  std::int32_t xyz_found = 0;  ///< bit k: coordinate k declared
};

/// Rank 0: the layout of `path` (usable = 0 when the fast path does not
/// apply) and its header lines (for the skeleton file). Throws InputError when
/// the file is shorter than its header says.
PlyLayout read_ply_layout(const std::string& path, std::vector<std::string>& lines);

/// Broadcasts rank 0's layout (collective).
void share_ply_layout(const Session& session, PlyLayout& layout);

/// This rank's rows: positions (3 per vertex) and triangle indices.
struct PlyBlock {
  std::vector<double> positions;
  std::vector<std::uint32_t> indices;
  bool triangles = true;  ///< false: a face with another count (fall back)
};

/// Reads this rank's byte ranges (no communication). Throws InputError on a
/// non-finite coordinate, an out-of-range index or a failed read.
PlyBlock read_ply_block(const Session& session, const std::string& path, const PlyLayout& layout);

/// Gathers every rank's block on rank 0 (collective; rank 0's `block` then
/// holds the whole mesh). Returns false on every rank when some rank found a
/// non-triangle face (the caller falls back to read_scene).
bool gather_ply_blocks(const Session& session, const PlyLayout& layout, PlyBlock& block);

/// Rank 0: the Scene read_scene(path) returns, from the gathered rows: the PLY
/// reader reads a skeleton file with the same header (so that names, warnings
/// and the writer's settings match), then the rows are put in.
Scene make_ply_scene(const std::string& path, const std::vector<std::string>& lines,
                     const PlyLayout& layout, PlyBlock&& all);

}  // namespace fairmesh::mpi
