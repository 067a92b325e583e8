#include <doctest/doctest.h>

#include "fairmesh/scene/scene.hpp"

using namespace fairmesh;

TEST_CASE("component sizes follow the glTF component types") {
  CHECK(component_size(ComponentType::u8) == 1);
  CHECK(component_size(ComponentType::i16) == 2);
  CHECK(component_size(ComponentType::u32) == 4);
  CHECK(component_size(ComponentType::f32) == 4);
}

TEST_CASE("primitive counts vertices from POSITION and faces from indices or face sizes") {
  Primitive p;
  AttributeStream pos{.name = "POSITION", .components = 3};
  pos.values.assign(5 * 3, 0.0);
  p.attributes.push_back(pos);
  p.indices = {0, 1, 2, 0, 2, 3, 0, 3, 4};
  CHECK(p.vertex_count() == 5);
  CHECK(p.face_count() == 3);
  CHECK(p.is_triangulated());
  p.indices = {0, 1, 2, 3, 0, 3, 4};
  p.face_sizes = {4, 3};
  CHECK(p.face_count() == 2);
  CHECK_FALSE(p.is_triangulated());
  CHECK(p.find("NORMAL") == nullptr);
  REQUIRE(p.find("POSITION") != nullptr);
  CHECK(p.find("POSITION")->count() == 5);
}
