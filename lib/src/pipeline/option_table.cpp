// The option tables' shared pieces: the one check of an option value against its spec (used
// by StageRegistry::validate and OptionTable::from) and the spec builder.

#include "pipeline/option_table.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace fairmesh::detail {

namespace {

std::string type_name(OptionType t) {
  switch (t) {
    case OptionType::boolean:
      return "a boolean";
    case OptionType::integer:
      return "an integer";
    case OptionType::number:
      return "a number";
    case OptionType::choice:
      return "one of";
    case OptionType::text:
      return "a string";
  }
  return "?";
}

// A given value in an error message: option_value_text(), strings quoted.
std::string describe(const OptionValue& v) {
  if (const auto* s = std::get_if<std::string>(&v)) return "\"" + *s + "\"";
  return option_value_text(v);
}

std::string range_text(const OptionSpec& s) {
  std::ostringstream o;
  const bool lo = std::isfinite(s.min), hi = std::isfinite(s.max);
  if (lo && hi)
    o << (s.min_exclusive ? "(" : "[") << s.min << ", " << s.max << "]";
  else if (lo)
    o << (s.min_exclusive ? "> " : ">= ") << s.min;
  else if (hi)
    o << "<= " << s.max;
  return o.str();
}

}  // namespace

std::string join_names(const std::vector<std::string>& items) {
  std::string s;
  for (const auto& i : items) s += (s.empty() ? "" : ", ") + i;
  return s;
}

OptionSpec option_spec(std::string name, OptionType type, std::string help, Range range,
                       std::vector<std::string> choices) {
  OptionSpec s;
  s.name = std::move(name);
  s.type = type;
  s.help = std::move(help);
  s.min = range.min;
  s.max = range.max;
  s.min_exclusive = range.min_exclusive;
  s.choices = std::move(choices);
  return s;
}

OptionValue check_value(const OptionSpec& spec, const OptionValue& given,
                        const std::string& where) {
  const std::string what = where + "option '" + spec.name + "' ";
  auto fail_type = [&] {
    std::string expect = type_name(spec.type);
    if (spec.type == OptionType::choice) expect += " " + join_names(spec.choices);
    throw InvalidArgument(what + "must be " + expect + " (got " + describe(given) + ")");
  };
  const std::string* text = std::get_if<std::string>(&given);
  switch (spec.type) {
    case OptionType::boolean: {
      if (const bool* b = std::get_if<bool>(&given)) return *b;
      if (text) {
        std::string t = *text;
        std::transform(t.begin(), t.end(), t.begin(),
                       [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
        if (t == "true" || t == "1" || t == "yes" || t == "on") return true;
        if (t == "false" || t == "0" || t == "no" || t == "off") return false;
      }
      fail_type();
      break;
    }
    case OptionType::integer: {
      long long v = 0;
      if (const long long* i = std::get_if<long long>(&given))
        v = *i;
      else if (text) {
        auto [p, ec] = std::from_chars(text->data(), text->data() + text->size(), v);
        if (ec != std::errc() || p != text->data() + text->size()) fail_type();
      } else if (const double* d = std::get_if<double>(&given);
                 d && std::floor(*d) == *d && std::abs(*d) < 9e15)
        v = static_cast<long long>(*d);
      else
        fail_type();
      if (static_cast<double>(v) < spec.min || static_cast<double>(v) > spec.max)
        throw InvalidArgument(what + "must be " + range_text(spec) + " (got " + std::to_string(v) +
                              ")");
      return v;
    }
    case OptionType::number: {
      double v = 0;
      if (const double* d = std::get_if<double>(&given))
        v = *d;
      else if (const long long* i = std::get_if<long long>(&given))
        v = static_cast<double>(*i);
      else if (text) {
        char* end = nullptr;
        v = std::strtod(text->c_str(), &end);
        if (text->empty() || end != text->c_str() + text->size()) fail_type();
      } else
        fail_type();
      if (!std::isfinite(v) || v < spec.min || v > spec.max ||
          (spec.min_exclusive && v == spec.min)) {
        std::ostringstream o;
        o << v;
        throw InvalidArgument(what + "must be " + range_text(spec) + " (got " + o.str() + ")");
      }
      return v;
    }
    case OptionType::choice: {
      if (!text) fail_type();
      if (std::find(spec.choices.begin(), spec.choices.end(), *text) == spec.choices.end())
        fail_type();
      return *text;
    }
    case OptionType::text: {
      if (!text) fail_type();
      return *text;
    }
  }
  return given;
}

}  // namespace fairmesh::detail

namespace fairmesh {

std::string option_value_text(const OptionValue& value) {
  return std::visit(
      [](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, bool>)
          return x ? "true" : "false";
        else if constexpr (std::is_same_v<T, std::string>)
          return x;
        else {
          std::ostringstream o;
          o << x;
          return o.str();
        }
      },
      value);
}

}  // namespace fairmesh
