#pragma once
// Stage options from Python keyword arguments: the names, types, defaults and ranges are the
// stages' own OptionSpecs (StageRegistry::builtin(), built from each stage's option table),
// the same ones the CLI's flags and the C API derive from; nothing is redeclared here.

#include <pybind11/pybind11.h>

#include <string>
#include <string_view>

#include "fairmesh/pipeline/pipeline.hpp"

namespace fairmesh::python {

namespace py = pybind11;

/// The built-in stages (created once, then only read: safe from any thread).
const StageRegistry& registry();

/// A Python bool, int, float or str as an option value; throws InvalidArgument naming
/// `where` (e.g. "denoise: option 'strength'") for another type.
OptionValue option_value(const py::handle& value, const std::string& where);
/// An option value as a Python object.
py::object to_python(const OptionValue& value);

/// `kwargs` as the validated options of `stage` (unknown names, wrong types, out-of-range
/// values raise InvalidArgument naming the option and what it accepts; missing options take
/// the stage's defaults).
StageOptions stage_options(std::string_view stage, const py::dict& kwargs);

/// The options of every stage: {stage: {option: {"type", "default", "help", "min", "max",
/// "min_exclusive", "choices"}}} (fairmesh.stages()).
py::dict stage_specs();

}  // namespace fairmesh::python
