#include "fairmesh/scene/scene.hpp"

#include <algorithm>
#include <numeric>

namespace fairmesh {

std::size_t component_size(ComponentType t) {
  switch (t) {
    case ComponentType::i8:
    case ComponentType::u8:
      return 1;
    case ComponentType::i16:
    case ComponentType::u16:
      return 2;
    case ComponentType::u32:
    case ComponentType::f32:
      return 4;
  }
  return 0;
}

namespace {
template <class Streams>
auto find_stream(Streams& streams, std::string_view name) -> decltype(&streams.front()) {
  for (auto& s : streams)
    if (s.name == name) return &s;
  return nullptr;
}
}  // namespace

const AttributeStream* MorphTarget::find(std::string_view attribute) const {
  return find_stream(attributes, attribute);
}
AttributeStream* MorphTarget::find(std::string_view attribute) {
  return find_stream(attributes, attribute);
}
const AttributeStream* Primitive::find(std::string_view attribute) const {
  return find_stream(attributes, attribute);
}
AttributeStream* Primitive::find(std::string_view attribute) {
  return find_stream(attributes, attribute);
}

std::size_t Primitive::vertex_count() const {
  const AttributeStream* p = find("POSITION");
  return p ? p->count() : 0;
}

std::size_t Primitive::face_count() const {
  if (!face_sizes.empty()) return face_sizes.size();
  if (mode == PrimitiveMode::triangles) return indices.size() / 3;
  return 0;
}

bool Primitive::is_triangulated() const {
  return std::all_of(face_sizes.begin(), face_sizes.end(), [](std::uint32_t s) { return s == 3; });
}

}  // namespace fairmesh
