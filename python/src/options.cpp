// Keyword arguments to StageOptions through the stages' OptionSpecs (options.hpp).

#include "options.hpp"

#include <pybind11/stl.h>

#include <cmath>

#include "fairmesh/core/error.hpp"

namespace fairmesh::python {

const StageRegistry& registry() {
  static const StageRegistry r = StageRegistry::builtin();
  return r;
}

OptionValue option_value(const py::handle& value, const std::string& where) {
  if (py::isinstance<py::bool_>(value)) return value.cast<bool>();
  if (py::isinstance<py::int_>(value)) return value.cast<long long>();
  if (py::isinstance<py::float_>(value)) return value.cast<double>();
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  // numpy scalars (np.float64, np.int32, np.bool_) by their Python value
  if (py::hasattr(value, "item") && py::hasattr(value, "dtype"))
    return option_value(value.attr("item")(), where);
  throw InvalidArgument(where + " must be a bool, int, float or str, got " +
                        py::str(py::type::of(value).attr("__name__")).cast<std::string>());
}

py::object to_python(const OptionValue& value) {
  return std::visit([](const auto& v) -> py::object { return py::cast(v); }, value);
}

StageOptions stage_options(std::string_view stage, const py::dict& kwargs) {
  StageOptions given;
  for (const auto& [key, value] : kwargs) {
    const auto name = key.cast<std::string>();
    given[name] = option_value(value, std::string(stage) + ": option '" + name + "'");
  }
  return registry().validate(stage, given);
}

namespace {

const char* type_name(OptionType t) {
  switch (t) {
    case OptionType::boolean:
      return "bool";
    case OptionType::integer:
      return "int";
    case OptionType::number:
      return "float";
    case OptionType::choice:
      return "choice";
    case OptionType::text:
      return "str";
  }
  return "str";
}

py::dict spec_dict(const OptionSpec& o) {
  py::dict d;
  d["type"] = type_name(o.type);
  d["default"] = to_python(o.default_value);
  d["help"] = o.help;
  if (o.type == OptionType::integer || o.type == OptionType::number) {
    d["min"] = o.min;
    d["max"] = o.max;
    d["min_exclusive"] = o.min_exclusive;
  }
  if (o.type == OptionType::choice) d["choices"] = o.choices;
  return d;
}

}  // namespace

py::dict stage_specs() {
  py::dict out;
  for (const StageInfo& info : registry().stages()) {
    py::dict options;
    for (const OptionSpec& o : info.options) options[o.name.c_str()] = spec_dict(o);
    out[info.name.c_str()] = options;
  }
  return out;
}

}  // namespace fairmesh::python
