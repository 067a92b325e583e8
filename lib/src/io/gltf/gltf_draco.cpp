// KHR_draco_mesh_compression: a primitive's Draco stream decoded on reading (the
// attributes in the formats their accessors declare) and encoded on writing, with
// Draco 1.5 (Debian's libdraco-dev).

#include <draco/attributes/attribute_octahedron_transform.h>
#include <draco/attributes/attribute_quantization_transform.h>
#include <draco/compression/decode.h>
#include <draco/compression/expert_encode.h>
#include <draco/mesh/mesh.h>

#include <algorithm>
#include <cmath>

#include "fairmesh/core/error.hpp"
#include "io/gltf/gltf_document.hpp"

namespace fairmesh::detail {
namespace {

constexpr const char* ext_name = "KHR_draco_mesh_compression";

const Json& draco_extension(const Json& prim) {
  return prim["extensions"][ext_name];
}

// The bytes of the extension's bufferView (ranges checked by check_buffer_ranges).
std::pair<const std::uint8_t*, std::size_t> stream_bytes(const SourceDocument& doc,
                                                         const Json& ext) {
  const Json& view = doc.json["bufferViews"][ext["bufferView"].get<std::size_t>()];
  const Bytes& buffer = doc.buffers[view["buffer"].get<std::size_t>()];
  const auto offset = static_cast<std::size_t>(view.value("byteOffset", 0.0));
  return {buffer.data() + offset, static_cast<std::size_t>(view["byteLength"].get<double>())};
}

// Decodes the stream as a mesh (triangles) or a point cloud (points).
std::unique_ptr<draco::PointCloud> decode_stream(const SourceDocument& doc, const Json& prim,
                                                 draco::Decoder& decoder, std::string& error) {
  const auto [data, size] = stream_bytes(doc, draco_extension(prim));
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(data), size);
  const int mode = prim.value("mode", 4);
  if (mode == 0) {
    auto r = decoder.DecodePointCloudFromBuffer(&buffer);
    if (r.ok()) return std::move(r).value();
    error = r.status().error_msg_string();
    return nullptr;
  }
  auto r = decoder.DecodeMeshFromBuffer(&buffer);
  if (r.ok()) return std::move(r).value();
  error = r.status().error_msg_string();
  return nullptr;
}

// glTF's normalised integer decoding (KHR_mesh_quantization / core §3.11).
double normalise(double raw, ComponentType type) {
  switch (type) {
    case ComponentType::i8:
      return std::max(raw / 127.0, -1.0);
    case ComponentType::u8:
      return raw / 255.0;
    case ComponentType::i16:
      return std::max(raw / 32767.0, -1.0);
    case ComponentType::u16:
      return raw / 65535.0;
    default:
      return raw;
  }
}

DecodedAccessor attribute_values(const draco::PointCloud& pc, const draco::PointAttribute& att,
                                 const Json& accessor) {
  DecodedAccessor d;
  d.components = type_components(accessor["type"].get<std::string>());
  d.component_type = static_cast<ComponentType>(accessor["componentType"].get<int>());
  d.normalized = accessor.value("normalized", false);
  const std::size_t n = pc.num_points();
  const auto c = static_cast<std::size_t>(d.components);
  d.values.assign(n * c, 0.0);
  std::vector<double> v(c);
  const bool integral_source =
      att.data_type() != draco::DT_FLOAT32 && att.data_type() != draco::DT_FLOAT64;
  for (std::size_t i = 0; i < n; ++i) {
    att.ConvertValue<double>(att.mapped_index(draco::PointIndex(static_cast<std::uint32_t>(i))),
                             static_cast<std::int8_t>(c), v.data());
    for (std::size_t k = 0; k < c; ++k) {
      double x = v[k];
      // Draco normalises integers it flagged normalised; raw integers of a
      // normalised accessor are normalised here, the way glTF reads them.
      if (d.normalized && integral_source && !att.normalized()) x = normalise(x, d.component_type);
      if (d.normalized) x = std::clamp(x, -1.0, 1.0);
      d.values[i * c + k] = x;
    }
  }
  return d;
}

draco::GeometryAttribute::Type draco_type(const std::string& semantic) {
  if (semantic == "POSITION") return draco::GeometryAttribute::POSITION;
  if (semantic == "NORMAL") return draco::GeometryAttribute::NORMAL;
  if (semantic.rfind("TEXCOORD_", 0) == 0) return draco::GeometryAttribute::TEX_COORD;
  if (semantic.rfind("COLOR_", 0) == 0) return draco::GeometryAttribute::COLOR;
  return draco::GeometryAttribute::GENERIC;
}

int add_attribute(draco::Mesh& mesh, const DracoInput& in, std::size_t vertices) {
  const draco::DataType type = in.integer ? draco::DT_UINT16 : draco::DT_FLOAT32;
  const auto c = static_cast<std::size_t>(in.components);
  draco::GeometryAttribute ga;
  ga.Init(draco_type(in.semantic), nullptr, static_cast<std::uint8_t>(c), type, false,
          static_cast<std::int64_t>(draco::DataTypeLength(type) * c), 0);
  const int id = mesh.AddAttribute(ga, true, static_cast<std::uint32_t>(vertices));
  draco::PointAttribute* pa = mesh.attribute(id);
  std::vector<float> f(c);
  std::vector<std::uint16_t> u(c);
  for (std::size_t i = 0; i < vertices; ++i) {
    const draco::AttributeValueIndex avi(static_cast<std::uint32_t>(i));
    for (std::size_t k = 0; k < c; ++k) {
      const double x = (*in.values)[i * c + k];
      f[k] = static_cast<float>(x);
      u[k] = static_cast<std::uint16_t>(std::clamp(std::nearbyint(x), 0.0, 65535.0));
    }
    if (in.integer)
      pa->SetAttributeValue(avi, u.data());
    else
      pa->SetAttributeValue(avi, f.data());
  }
  return id;
}

// Decodes an encoded stream again: the counts and bounds the accessors declare.
// Every decoded point i has input vertex i's position within one quantisation step.
bool same_order(const draco::PointAttribute& pos, const draco::Mesh& mesh, const DracoInput& in,
                std::size_t vertices) {
  if (mesh.num_points() != vertices || in.values->size() < 3 * vertices) return false;
  double extent = 0;
  for (int k = 0; k < 3; ++k) {
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t i = 0; i < vertices; ++i) {
      lo = std::min(lo, (*in.values)[3 * i + static_cast<std::size_t>(k)]);
      hi = std::max(hi, (*in.values)[3 * i + static_cast<std::size_t>(k)]);
    }
    if (vertices > 0) extent = std::max(extent, hi - lo);
  }
  const int bits = in.quantization_bits > 0 ? in.quantization_bits : 24;
  const double step = extent / static_cast<double>((1 << std::min(bits, 30)) - 1);
  const double tolerance = 1.01 * step + 1e-6 * extent + 1e-30;
  float v[3];
  for (std::uint32_t i = 0; i < vertices; ++i) {
    pos.ConvertValue<float>(pos.mapped_index(draco::PointIndex(i)), 3, v);
    for (std::size_t k = 0; k < 3; ++k)
      if (!(std::abs(static_cast<double>(v[k]) - (*in.values)[3 * i + k]) <= tolerance))
        return false;
  }
  return true;
}

// Decodes the stream written. With `order_of` (the input POSITION), also checks that
// every decoded point is its input vertex, within one quantisation step.
void verify(DracoOutput& out, const std::string& what, const DracoInput* order_of,
            std::size_t vertices) {
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(out.bytes.data()), out.bytes.size());
  draco::Decoder decoder;
  auto r = decoder.DecodeMeshFromBuffer(&buffer);
  if (!r.ok())
    throw OutputError(what + ": the Draco stream written does not decode (" +
                      r.status().error_msg_string() + ")");
  const std::unique_ptr<draco::Mesh> mesh = std::move(r).value();
  out.points = mesh->num_points();
  out.corners = static_cast<std::size_t>(mesh->num_faces()) * 3;
  const draco::PointAttribute* pos = mesh->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (!pos) {
    out.order_kept = !order_of;
    return;
  }
  if (order_of) out.order_kept = same_order(*pos, *mesh, *order_of, vertices);
  out.position_min.assign(3, INFINITY);
  out.position_max.assign(3, -INFINITY);
  float v[3];
  for (std::uint32_t i = 0; i < mesh->num_points(); ++i) {
    pos->ConvertValue<float>(pos->mapped_index(draco::PointIndex(i)), 3, v);
    for (int k = 0; k < 3; ++k) {
      out.position_min[k] = std::min(out.position_min[k], static_cast<double>(v[k]));
      out.position_max[k] = std::max(out.position_max[k], static_cast<double>(v[k]));
    }
  }
}

}  // namespace

bool has_draco(const Json& prim) {
  const auto ext = prim.find("extensions");
  return ext != prim.end() && ext->is_object() && ext->contains(ext_name);
}

DracoGeometry decode_draco(const SourceDocument& doc, const Json& prim, const std::string& file,
                           const std::string& where) {
  const std::string prefix = file + ": " + where + " (" + ext_name + "): ";
  const Json& ext = draco_extension(prim);
  if (!ext.is_object() || !ext.contains("bufferView") || !ext["bufferView"].is_number() ||
      !ext.contains("attributes") || !ext["attributes"].is_object())
    throw InputError(prefix + "needs a bufferView and an attributes object");
  if (ext["bufferView"].get<std::size_t>() >= doc.json.value("bufferViews", Json::array()).size())
    throw InputError(prefix + "bufferView " + ext["bufferView"].dump() + " does not exist");
  draco::Decoder decoder;
  std::string error;
  const std::unique_ptr<draco::PointCloud> pc = decode_stream(doc, prim, decoder, error);
  if (!pc) throw InputError(prefix + "corrupt Draco stream (" + error + ")");
  DracoGeometry g;
  const Json& accessors = doc.json["accessors"];
  for (const auto& [semantic, index] : prim["attributes"].items()) {
    const Json& accessor = accessors[index.get<std::size_t>()];
    const auto id = ext["attributes"].find(semantic);
    if (id == ext["attributes"].end()) continue;  // stored uncompressed beside the stream
    const draco::PointAttribute* att =
        id->is_number() ? pc->GetAttributeByUniqueId(id->get<std::uint32_t>()) : nullptr;
    if (!att)
      throw InputError(prefix + semantic + ": attribute id " + id->dump() +
                       " is not in the Draco stream");
    const auto count = static_cast<std::size_t>(accessor["count"].get<double>());
    if (count != pc->num_points())
      throw InputError(prefix + semantic + ": the stream decodes " +
                       std::to_string(pc->num_points()) + " vertices but accessor " + index.dump() +
                       " declares " + std::to_string(count));
    g.attributes.emplace_back(semantic, attribute_values(*pc, *att, accessor));
  }
  if (const auto* mesh = dynamic_cast<const draco::Mesh*>(pc.get())) {
    g.indices.reserve(static_cast<std::size_t>(mesh->num_faces()) * 3);
    for (draco::FaceIndex f(0); f < mesh->num_faces(); ++f)
      for (int k = 0; k < 3; ++k) g.indices.push_back(mesh->face(f)[k].value());
    if (prim.contains("indices")) {
      const auto count = static_cast<std::size_t>(
          accessors[prim["indices"].get<std::size_t>()]["count"].get<double>());
      if (count != g.indices.size())
        throw InputError(prefix + "the stream decodes " + std::to_string(g.indices.size()) +
                         " indices but accessor " + prim["indices"].dump() + " declares " +
                         std::to_string(count));
    }
  }
  return g;
}

std::map<std::string, int> draco_quantization_bits(const SourceDocument& doc, const Json& prim) {
  std::map<std::string, int> bits;
  draco::Decoder decoder;
  for (const auto t : {draco::GeometryAttribute::POSITION, draco::GeometryAttribute::NORMAL,
                       draco::GeometryAttribute::TEX_COORD, draco::GeometryAttribute::COLOR,
                       draco::GeometryAttribute::GENERIC})
    decoder.SetSkipAttributeTransform(t);
  std::string error;
  const std::unique_ptr<draco::PointCloud> pc = decode_stream(doc, prim, decoder, error);
  if (!pc) return bits;
  for (const auto& [semantic, id] : draco_extension(prim)["attributes"].items()) {
    const draco::PointAttribute* att =
        id.is_number() ? pc->GetAttributeByUniqueId(id.get<std::uint32_t>()) : nullptr;
    if (!att || !att->GetAttributeTransformData()) continue;
    const auto type = att->GetAttributeTransformData()->transform_type();
    if (type == draco::ATTRIBUTE_QUANTIZATION_TRANSFORM) {
      draco::AttributeQuantizationTransform q;
      if (q.InitFromAttribute(*att)) bits[semantic] = q.quantization_bits();
    } else if (type == draco::ATTRIBUTE_OCTAHEDRON_TRANSFORM) {
      draco::AttributeOctahedronTransform o;
      if (o.InitFromAttribute(*att)) bits[semantic] = o.quantization_bits();
    }
  }
  return bits;
}

int default_draco_bits(const std::string& semantic) {
  if (semantic == "POSITION") return 11;
  if (semantic.rfind("TEXCOORD_", 0) == 0) return 10;
  return 8;
}

DracoOutput encode_draco(const std::vector<DracoInput>& attributes,
                         const std::vector<std::uint32_t>& triangles, std::size_t vertices,
                         const std::string& what, bool keep_order) {
  draco::Mesh mesh;
  mesh.set_num_points(static_cast<std::uint32_t>(vertices));
  mesh.SetNumFaces(triangles.size() / 3);
  for (std::size_t f = 0; f < triangles.size() / 3; ++f)
    mesh.SetFace(draco::FaceIndex(static_cast<std::uint32_t>(f)),
                 {draco::PointIndex(triangles[3 * f]), draco::PointIndex(triangles[3 * f + 1]),
                  draco::PointIndex(triangles[3 * f + 2])});
  DracoOutput out;
  std::vector<int> att_ids;
  for (const DracoInput& in : attributes) {
    att_ids.push_back(add_attribute(mesh, in, vertices));
    out.ids.push_back(static_cast<int>(mesh.attribute(att_ids.back())->unique_id()));
  }
  draco::ExpertEncoder encoder(mesh);
  for (std::size_t k = 0; k < attributes.size(); ++k)
    if (!attributes[k].integer && attributes[k].quantization_bits > 0)
      encoder.SetAttributeQuantization(att_ids[k], attributes[k].quantization_bits);
  encoder.SetSpeedOptions(3, 3);  // compression level 7, draco_encoder's default
  encoder.SetEncodingMethod(keep_order ? draco::MESH_SEQUENTIAL_ENCODING
                                       : draco::MESH_EDGEBREAKER_ENCODING);
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeToBuffer(&buffer);
  if (!status.ok())
    throw OutputError(what + ": Draco cannot encode the primitive (" + status.error_msg_string() +
                      ")");
  out.bytes.assign(buffer.data(), buffer.data() + buffer.size());
  const DracoInput* position = nullptr;
  for (const DracoInput& in : attributes)
    if (in.semantic == "POSITION" && in.components == 3) position = &in;
  verify(out, what, keep_order ? position : nullptr, vertices);
  return out;
}

}  // namespace fairmesh::detail
