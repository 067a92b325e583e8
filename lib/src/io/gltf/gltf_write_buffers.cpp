// glTF writer: bufferViews compacted and laid out in one buffer, and the output files
// (.gltf + .bin, data URIs, or .glb) written atomically; see gltf_write.cpp.

#include "io/gltf/gltf_writer.hpp"

namespace fairmesh::detail::gltf_writer {

void for_each_view_ref(Json& j, const std::function<void(Json&)>& f) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() == "extras") continue;
      if (it.key() == "bufferView" && is_index(it.value())) {
        f(it.value());
      } else {
        for_each_view_ref(it.value(), f);
      }
    }
  } else if (j.is_array()) {
    for (Json& e : j) for_each_view_ref(e, f);
  }
}

bool all_extensions_known(const Json& root) {
  if (!root.contains("extensionsUsed")) return true;
  static const char* prefixes[] = {"KHR_materials_", "KHR_texture_", "EXT_texture_"};
  static const std::set<std::string> names = {
      "KHR_mesh_quantization",  "KHR_lights_punctual",        "KHR_xmp_json_ld",
      "KHR_animation_pointer",  "KHR_draco_mesh_compression", "EXT_mesh_gpu_instancing",
      "MSFT_texture_dds",       "KHR_node_visibility",        "MSFT_lod",
      "KHR_materials_variants", "EXT_meshopt_compression"};
  for (const Json& e : root["extensionsUsed"]) {
    const std::string n = e.get<std::string>();
    bool known = names.count(n) != 0;
    for (const char* p : prefixes) known = known || n.rfind(p, 0) == 0;
    if (!known) return false;
  }
  return true;
}

// Views read only by accessors lose the byte ranges no accessor reads any more
// (positions rewritten out of a view they shared with normals, say); the
// accessors' byteOffsets follow. Offsets keep their value modulo 4, so
// alignment is unchanged. Views referenced by anything else are kept whole.
void Writer::compact_views(std::vector<ViewData>& layout, const std::vector<std::int64_t>& slot) {
  if (!json_.contains("accessors")) return;
  std::vector<char> pinned(old_view_count_, 0);
  auto pin = [&](Json& v) {
    const auto k = v.get<std::size_t>();
    if (k < pinned.size()) pinned[k] = 1;
  };
  for (auto it = json_.begin(); it != json_.end(); ++it)
    if (it.key() != "accessors") for_each_view_ref(it.value(), pin);
  struct Use {
    std::size_t start, end;
    Json* holder;  // the object whose byteOffset locates the range
  };
  std::vector<std::vector<Use>> uses(old_view_count_);
  Json& views = json_["bufferViews"];
  for (Json& a : json_["accessors"]) {
    if (a.contains("extensions")) for_each_view_ref(a["extensions"], pin);
    const std::string type = a["type"].get<std::string>();
    const auto csize = component_size(static_cast<ComponentType>(a["componentType"].get<int>()));
    const std::size_t elem = element_size(type_components(type), type.rfind("MAT", 0) == 0, csize);
    const auto count = static_cast<std::size_t>(a["count"].get<double>());
    auto use = [&](Json& holder, std::size_t bytes_per, std::size_t n, bool strided) {
      if (!holder.contains("bufferView")) return;
      const auto k = holder["bufferView"].get<std::size_t>();
      if (k >= old_view_count_) return;
      const auto off = static_cast<std::size_t>(holder.value("byteOffset", 0.0));
      std::size_t stride = bytes_per;
      if (strided && views[k].contains("byteStride"))
        stride = static_cast<std::size_t>(views[k]["byteStride"].get<double>());
      const std::size_t end = n == 0 ? off : off + stride * (n - 1) + bytes_per;
      uses[k].push_back({off, end, &holder});
    };
    use(a, elem, count, true);
    if (a.contains("sparse")) {
      Json& sp = a["sparse"];
      const auto n = static_cast<std::size_t>(sp["count"].get<double>());
      const auto isize =
          component_size(static_cast<ComponentType>(sp["indices"]["componentType"].get<int>()));
      use(sp["indices"], isize, n, false);
      use(sp["values"], elem, n, false);
    }
  }
  for (std::size_t k = 0; k < old_view_count_; ++k) {
    if (pinned[k] || slot[k] < 0 || uses[k].empty()) continue;
    if (layout[static_cast<std::size_t>(slot[k])].fallback) continue;  // compressed as it was
    ViewData& d = layout[static_cast<std::size_t>(slot[k])];
    std::vector<Use>& u = uses[k];
    std::sort(u.begin(), u.end(), [](const Use& a, const Use& b) { return a.start < b.start; });
    std::vector<Segment> segs;
    for (const Use& x : u) {
      if (!segs.empty() && x.start <= segs.back().end) {
        segs.back().end = std::max(segs.back().end, x.end);
      } else {
        segs.push_back({x.start, x.end, 0});
      }
    }
    // Read whole but for the last element's padding: kept whole with --compress meshopt,
    // which encodes whole views of elements only.
    const std::size_t padding =
        options_.compression == WriteCompression::meshopt && views[k].contains("byteStride")
            ? static_cast<std::size_t>(views[k]["byteStride"].get<double>()) - 1
            : 0;
    if (segs.size() == 1 && segs[0].start == 0 && segs[0].end + padding >= d.length) continue;
    std::size_t pos = 0;
    for (Segment& g : segs) {
      g.new_start = pos + (g.start % 4 + 4 - pos % 4) % 4;
      pos = g.new_start + (g.end - g.start);
    }
    for (const Use& x : u) {
      const Segment& g = *std::find_if(segs.begin(), segs.end(), [&](const Segment& s) {
        return x.start >= s.start && x.start < std::max(s.end, s.start + 1);
      });
      const std::size_t moved = x.start - g.start + g.new_start;
      if (moved != 0 || x.holder->contains("byteOffset")) (*x.holder)["byteOffset"] = moved;
    }
    d.segments = std::move(segs);
    d.length = pos;
  }
}

Bytes Writer::layout_buffers() {
  Json empty_views = Json::array();
  Json& views = json_.contains("bufferViews") ? json_["bufferViews"] : empty_views;
  // Which views are still referenced.
  std::vector<char> used(old_view_count_ + new_views_.size(), 0);
  for_each_view_ref(json_, [&](Json& v) {
    const auto k = v.get<std::size_t>();
    if (k < used.size()) used[k] = 1;
  });
  const bool drop_unused = all_extensions_known(json_);
  std::vector<ViewData> layout;
  std::vector<std::int64_t> remap(used.size(), -1);
  for (std::size_t k = 0; k < old_view_count_; ++k) {
    if (!used[k] && drop_unused) continue;
    const Json& v = views[k];
    ViewData d;
    const auto buffer = v["buffer"].get<std::size_t>();
    d.source = &src_.buffers[buffer];
    d.old = true;
    d.source_buffer = buffer;
    d.offset = static_cast<std::size_t>(v.value("byteOffset", 0.0));
    d.length = static_cast<std::size_t>(v["byteLength"].get<double>());
    // Same offset modulo 4 as before: accessors keep their alignment.
    d.align_mod = d.offset % 4;
    d.json = v;
    keep_meshopt_view(d, k);
    remap[k] = static_cast<std::int64_t>(layout.size());
    layout.push_back(std::move(d));
  }
  if (drop_unused) compact_views(layout, remap);
  for (std::size_t k = 0; k < new_views_.size(); ++k) {
    // A view written for an accessor that then became a Draco description.
    if (!used[old_view_count_ + k] && drop_unused) continue;
    remap[old_view_count_ + k] = static_cast<std::int64_t>(layout.size());
    layout.push_back(std::move(new_views_[k]));
  }
  for_each_view_ref(json_, [&](Json& v) {
    const auto k = v.get<std::size_t>();
    if (k < remap.size() && remap[k] >= 0) v = remap[k];
  });
  settle_meshopt(layout);

  // Old views keep their relative order in their source buffer (an unchanged
  // single-buffer document gets its buffer back byte for byte); new views follow.
  std::vector<std::size_t> order(layout.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  auto rank = [&](std::size_t k) {
    const ViewData& d = layout[k];
    // A compressed source view is placed by its compressed bytes.
    if (d.old && d.packed_source) return std::make_tuple(0, d.packed_buffer, d.packed_offset);
    return std::make_tuple(d.old ? 0 : 1, d.source_buffer, d.old ? d.offset : k);
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return rank(a) < rank(b); });
  // Compressed views: their data is addressed in the fallback buffer, their
  // compressed bytes are stored in buffer 0.
  std::size_t total = 0, fallback_total = 0;
  std::vector<std::size_t> at(layout.size(), 0);
  for (const std::size_t k : order) {
    if (layout[k].fallback) {
      fallback_total = (fallback_total + 3) / 4 * 4 + layout[k].align_mod;
      at[k] = fallback_total;
      fallback_total += layout[k].length;
      total = (total + 3) / 4 * 4;
      layout[k].meshopt_ext["byteOffset"] = total;
      total += layout[k].packed_length;
      continue;
    }
    total = (total + 3) / 4 * 4 + layout[k].align_mod;
    at[k] = total;
    total += layout[k].length;
  }
  Bytes buffer(total, 0);
  for (const std::size_t k : order) {
    const ViewData& d = layout[k];
    if (d.fallback) {
      const std::uint8_t* from = d.packed_source ? d.packed_source : d.packed.data();
      std::memcpy(buffer.data() + d.meshopt_ext["byteOffset"].get<std::size_t>(), from,
                  d.packed_length);
      continue;
    }
    if (!d.segments.empty()) {
      for (const Segment& g : d.segments)
        std::memcpy(buffer.data() + at[k] + g.new_start, d.source->data() + d.offset + g.start,
                    g.end - g.start);
      continue;
    }
    const std::uint8_t* from = d.source ? d.source->data() + d.offset : d.bytes.data();
    if (d.length) std::memcpy(buffer.data() + at[k], from, d.length);
  }
  Json out_views = Json::array();
  for (std::size_t k = 0; k < layout.size(); ++k) {
    Json v = std::move(layout[k].json);
    v["buffer"] = layout[k].fallback ? 1 : 0;
    if (at[k] != 0 || v.contains("byteOffset")) v["byteOffset"] = at[k];
    v["byteLength"] = layout[k].length;
    if (layout[k].fallback) {
      if (!v.contains("extensions") || !v["extensions"].is_object())
        v["extensions"] = Json::object();
      layout[k].meshopt_ext["buffer"] = 0;
      v["extensions"]["EXT_meshopt_compression"] = std::move(layout[k].meshopt_ext);
    }
    out_views.push_back(std::move(v));
  }
  const bool meshopt =
      std::any_of(layout.begin(), layout.end(), [](const ViewData& d) { return d.fallback; });
  if (meshopt) {
    add_string(json_, "extensionsUsed", "EXT_meshopt_compression");
    add_string(json_, "extensionsRequired", "EXT_meshopt_compression");
  } else {
    erase_string(json_, "extensionsUsed", "EXT_meshopt_compression");
    erase_string(json_, "extensionsRequired", "EXT_meshopt_compression");
  }
  if (out_views.empty()) {
    json_.erase("bufferViews");
    json_.erase("buffers");
    return buffer;
  }
  json_["bufferViews"] = std::move(out_views);
  Json b = Json::object();
  if (json_.contains("buffers") && !json_["buffers"].empty()) {
    const Json& old = json_["buffers"][0];
    if (old.contains("name")) b["name"] = old["name"];
    if (old.contains("extras")) b["extras"] = old["extras"];
  }
  b["byteLength"] = buffer.size();
  json_["buffers"] = Json::array({std::move(b)});
  if (meshopt) {
    Json fallback = {{"byteLength", fallback_total}};
    fallback["extensions"]["EXT_meshopt_compression"] = {{"fallback", true}};
    json_["buffers"].push_back(std::move(fallback));
  }
  return buffer;
}

// A source view that was meshopt-compressed: written compressed, its compressed
// bytes copied as they are, when meshopt is kept; else decompressed.
void Writer::keep_meshopt_view(ViewData& d, std::size_t view) {
  if (view >= src_.meshopt_views.size() || !src_.meshopt_views[view]) return;
  Json& exts = d.json["extensions"];
  const Json ext = exts["EXT_meshopt_compression"];
  exts.erase("EXT_meshopt_compression");
  if (exts.empty()) d.json.erase("extensions");
  if (options_.compression != WriteCompression::keep &&
      options_.compression != WriteCompression::meshopt)
    return;
  d.fallback = true;
  d.packed_buffer = ext["buffer"].get<std::size_t>();
  d.packed_offset = static_cast<std::size_t>(ext.value("byteOffset", 0.0));
  d.packed_source = src_.buffers[d.packed_buffer].data() + d.packed_offset;
  d.packed_length = static_cast<std::size_t>(ext["byteLength"].get<double>());
  d.meshopt_ext = ext;
}

namespace {

// Accessors that only serve as the indices of TRIANGLES primitives.
std::vector<char> triangle_list_indices(const Json& root) {
  std::vector<char> mark(root.value("accessors", Json::array()).size(), 0);  // 1 yes, 2 no
  for (const Json& mesh : root.value("meshes", Json::array()))
    for (const Json& prim : mesh.value("primitives", Json::array())) {
      if (!prim.contains("indices") || !is_index(prim["indices"])) continue;
      const auto a = prim["indices"].get<std::size_t>();
      if (a >= mark.size()) continue;
      const bool triangles = prim.value("mode", 4) == 4;
      mark[a] = triangles && mark[a] != 2 ? 1 : 2;
    }
  for (char& m : mark) m = m == 1;
  return mark;
}

// The codec for an uncompressed source view (--compress meshopt): ATTRIBUTES for
// vertex data with a stride that is a multiple of 4, TRIANGLES for index data of 2 or 4
// bytes that only holds whole triangles of TRIANGLES primitives (the codec may rotate a
// triangle's corners, winding kept), else INDICES (order kept); nullopt when the view
// holds neither in a form meshopt encodes.
struct Codec {
  MeshoptMode mode = MeshoptMode::attributes;
  std::size_t stride = 0;
  IndexRanges reorder;  // TRIANGLES: the accessors' ranges, each may be put in cache order
};

std::optional<Codec> source_view_codec(const Json& root, const Json& view, std::size_t index,
                                       const std::vector<char>& triangles) {
  const int target = view.value("target", 0);
  if (view.contains("byteStride"))
    return Codec{MeshoptMode::attributes,
                 static_cast<std::size_t>(view["byteStride"].get<double>())};
  std::size_t element = 0;
  IndexRanges ranges;
  bool whole_triangles = true;
  const Json& accessors = root.value("accessors", Json::array());
  for (std::size_t k = 0; k < accessors.size(); ++k) {
    const Json& a = accessors[k];
    if (!a.contains("bufferView") || a["bufferView"].get<std::size_t>() != index) continue;
    const std::string type = a["type"].get<std::string>();
    const auto csize = component_size(static_cast<ComponentType>(a["componentType"].get<int>()));
    const std::size_t e = element_size(type_components(type), type.rfind("MAT", 0) == 0, csize);
    if (element != 0 && e != element) return std::nullopt;
    element = e;
    ranges.emplace_back(static_cast<std::size_t>(a.value("byteOffset", 0.0)) / e,
                        static_cast<std::size_t>(a["count"].get<double>()));
    whole_triangles = whole_triangles && triangles[k] &&
                      static_cast<std::size_t>(a.value("byteOffset", 0.0)) % (3 * e) == 0 &&
                      static_cast<std::size_t>(a["count"].get<double>()) % 3 == 0;
  }
  if (element == 0) return std::nullopt;
  const auto length = static_cast<std::size_t>(view["byteLength"].get<double>());
  if (target == target_element_array_buffer) {
    if (!whole_triangles || length % (3 * element) != 0)
      return Codec{MeshoptMode::indices, element};
    // Accessors that overlap (one range read by two) keep their order.
    std::sort(ranges.begin(), ranges.end());
    for (std::size_t r = 1; r < ranges.size(); ++r)
      if (ranges[r].first < ranges[r - 1].first + ranges[r - 1].second) {
        ranges.clear();
        break;
      }
    return Codec{MeshoptMode::triangles, element, ranges};
  }
  if (target == target_array_buffer) return Codec{MeshoptMode::attributes, element};
  return std::nullopt;
}

}  // namespace

// Compresses the views to be written with meshopt: new views of primitives written
// with meshopt, and with --compress meshopt also the source's uncompressed vertex
// and index views. A view meshopt cannot encode stays uncompressed.
void Writer::settle_meshopt(std::vector<ViewData>& layout) {
  const bool all = options_.compression == WriteCompression::meshopt;
  const std::vector<char> triangles = all ? triangle_list_indices(json_) : std::vector<char>();
  for (std::size_t k = 0; k < layout.size(); ++k) {
    ViewData& d = layout[k];
    if (d.fallback || !d.segments.empty()) continue;
    std::optional<MeshoptStream> stream;
    const std::uint8_t* data = d.source ? d.source->data() + d.offset : d.bytes.data();
    if (d.meshopt) {
      // A new view holds one accessor.
      stream = encode_meshopt(data, d.length, d.stride, d.mode, {{0, d.length / d.stride}});
      if (d.filter != MeshoptFilter::none) {
        // The bytes are only meaningful through the filter: they cannot stay raw.
        if (!stream)
          throw OutputError(file_ + ": bufferView " + std::to_string(k) + ": the " +
                            meshopt_filter_name(d.filter) + "-filtered data does not encode");
        stream->extension["filter"] = meshopt_filter_name(d.filter);
      }
    } else if (all && d.old) {
      // json_ already refers to views by their index in `layout`.
      if (const auto codec = source_view_codec(json_, d.json, k, triangles))
        stream = encode_meshopt(data, d.length, codec->stride, codec->mode, codec->reorder);
    }
    if (!stream) continue;
    d.fallback = true;
    d.packed = std::move(stream->bytes);
    d.packed_length = d.packed.size();
    d.meshopt_ext = std::move(stream->extension);
  }
}

using Span = std::pair<const std::uint8_t*, std::size_t>;

void write_spans(const fs::path& tmp, const std::vector<Span>& spans, const std::string& file) {
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) throw OutputError(file + ": cannot open '" + tmp.string() + "' for writing");
  for (const auto& [data, size] : spans)
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) throw OutputError(file + ": write error (disk full?)");
}

void Writer::write_files(const Bytes& buffer) {
  // Every file as a list of byte ranges; the main file comes first and is renamed last.
  struct File {
    fs::path path;
    std::vector<Span> spans;
  };
  std::vector<File> files;
  std::string text;
  std::array<std::uint32_t, 5> header{};
  std::array<std::uint32_t, 2> bin_header{};
  static const std::uint8_t zeros[4] = {0, 0, 0, 0};
  auto bytes_of = [](const auto& a) {
    return Span{reinterpret_cast<const std::uint8_t*>(a.data()), a.size() * sizeof(a[0])};
  };
  if (format_ == FileFormat::glb) {
    if (!buffer.empty()) json_["buffers"][0].erase("uri");
    text = dump_json();
    while (text.size() % 4 != 0) text += ' ';  // the JSON chunk is padded with spaces
    const std::size_t bin_padded = (buffer.size() + 3) / 4 * 4;
    const std::size_t total = 12 + 8 + text.size() + (buffer.empty() ? 0 : 8 + bin_padded);
    if (total > 0xFFFFFFFFull)
      throw OutputError(file_ + ": the GLB would be " + std::to_string(total) +
                        " bytes, more than the format's 4 GiB limit (write .gltf instead)");
    header = {0x46546C67, 2, static_cast<std::uint32_t>(total),
              static_cast<std::uint32_t>(text.size()), 0x4E4F534A};
    File f{path_, {bytes_of(header), bytes_of(text)}};
    if (!buffer.empty()) {
      bin_header = {static_cast<std::uint32_t>(bin_padded), 0x004E4942};
      f.spans.push_back(bytes_of(bin_header));
      f.spans.push_back(bytes_of(buffer));
      f.spans.push_back({zeros, bin_padded - buffer.size()});  // BIN is padded with zeros
    }
    files.push_back(std::move(f));
  } else {
    fs::path bin_path = path_;
    bin_path.replace_extension(".bin");
    if (!buffer.empty()) {
      if (options_.embed_buffers) {
        json_["buffers"][0]["uri"] =
            "data:application/octet-stream;base64," + base64_encode(buffer.data(), buffer.size());
      } else {
        json_["buffers"][0]["uri"] = percent_encode_path(bin_path.filename().string());
      }
    }
    text = dump_json();
    if (options_.pretty) text += '\n';
    files.push_back({path_, {bytes_of(text)}});
    if (!buffer.empty() && !options_.embed_buffers) files.push_back({bin_path, {bytes_of(buffer)}});
  }
  for (const auto& [p, bytes] : extra_files_) files.push_back({p, {bytes_of(*bytes)}});

  // Image copies may go to subfolders of the output folder (never the folder itself).
  std::error_code ec;
  const fs::path out_dir = fs::absolute(path_, ec).parent_path();
  if (!fs::is_directory(out_dir, ec))
    throw OutputError(file_ + ": output folder '" + out_dir.string() + "' does not exist");
  for (const auto& [p, bytes] : extra_files_) {
    fs::create_directories(p.parent_path(), ec);
    if (ec)
      throw OutputError(file_ + ": cannot create folder '" + p.parent_path().string() + "' (" +
                        ec.message() + ")");
  }
  // Nested atomic writes: all temporary files are complete before any rename.
  std::vector<fs::path> tmps(files.size());
  std::function<void(std::size_t)> level = [&](std::size_t i) {
    if (i == files.size()) {
      for (std::size_t k = 0; k < files.size(); ++k)
        write_spans(tmps[k], files[k].spans, files[k].path.string());
      return;
    }
    write_atomically(files[i].path, [&](const fs::path& tmp) {
      tmps[i] = tmp;
      level(i + 1);
    });
  };
  level(0);
}

}  // namespace fairmesh::detail::gltf_writer
