#pragma once
// Private: one declarative table per stage. An OptionTable<Options> binds every option of a
// stage once (name, help, range or choices, and where its value lives in the stage's options
// struct) and derives from that:
//   specs()  the StageInfo's OptionSpecs, each default read from a default-constructed Options
//            (or a documented stage_default() where the stage's default is not the library's);
//   from()   Options from StageOptions (missing options take the defaults; a wrong type, an
//            out-of-range value or an unknown choice throws InvalidArgument naming the option);
//   to()     StageOptions from Options, so that from(to(o)) equals o on every bound option.
//
//   OptionTable<DenoiseOptions> t("denoise");
//   t.number("strength", "0 barely smooths, 1 smooths strongly",
//            [](auto& o) -> auto& { return o.strength; }, {0.0, 1.0});
//   t.choice("boundary", "boundary vertices", [](auto& o) -> auto& { return o.boundary; },
//            Choices<BoundaryMode>{{"fixed", BoundaryMode::fixed}, {"free", BoundaryMode::free}});
//
// An accessor is a lambda returning a reference to the member (nested members work:
// `return o.feature_detection.feature_angle;`); it is called with both `Options&` and
// `const Options&`. Options whose value is not one member as it is (a sentinel such as
// denoise's lambda = 0, a bool shown as a choice) are bound with custom().

#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "fairmesh/core/error.hpp"
#include "fairmesh/pipeline/pipeline.hpp"

namespace fairmesh::detail {

/// The range of a number or integer option: [min, max], or (min, max] with min_exclusive.
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_exclusive = false;
};

/// The option strings of an enumeration's values, in the order the option lists them. One
/// list per enumeration (pipeline/stages/stage_choices.hpp for those of several stages).
template <class E>
using Choices = std::vector<std::pair<std::string, E>>;

/// "a, b, c".
std::string join_names(const std::vector<std::string>& items);

/// Checks one value against its spec (the registry's check, StageRegistry::validate):
/// integers are accepted for numbers and inline-syntax strings ("0.5", "true") for every type;
/// returns the value as the spec's type. Throws InvalidArgument "<where>option 'NAME' must be
/// ...".
OptionValue check_value(const OptionSpec& spec, const OptionValue& value, const std::string& where);

/// An OptionSpec without its default (the table reads that from the options struct).
OptionSpec option_spec(std::string name, OptionType type, std::string help, Range range = {},
                       std::vector<std::string> choices = {});

/// The name of `value` in `choices`; throws InvalidArgument naming `what` when it has none.
template <class E>
const std::string& choice_name(const Choices<E>& choices, const E& value, const std::string& what) {
  for (const auto& [name, v] : choices)
    if (v == value) return name;
  throw InvalidArgument(what + ": the value has no name among its choices");
}

/// The value named `name`; throws InvalidArgument naming `what` and listing the choices.
template <class E>
E choice_value(const Choices<E>& choices, const std::string& name, const std::string& what) {
  std::vector<std::string> names;
  for (const auto& [n, v] : choices) {
    if (n == name) return v;
    names.push_back(n);
  }
  throw InvalidArgument(what + " must be one of " + join_names(names) + " (got \"" + name + "\")");
}

template <class Options>
class OptionTable {
 public:
  using Get = std::function<OptionValue(const Options&)>;
  /// Receives the value already checked against the spec (as the spec's type).
  using Set = std::function<void(Options&, const OptionValue&)>;
  /// Cross-option rules, run at the end of from() with every option checked.
  using Finish = std::function<void(Options&, const StageOptions&)>;

  explicit OptionTable(std::string stage) : stage_(std::move(stage)) {}

  /// A floating-point member.
  template <class Access>
  OptionTable& number(std::string name, std::string help, Access access, Range range = {}) {
    using M = Member<Access>;
    static_assert(std::is_floating_point_v<M>, "number(): the member must be floating point");
    return custom(
        option_spec(std::move(name), OptionType::number, std::move(help), range),
        [access](const Options& o) -> OptionValue { return static_cast<double>(access(o)); },
        [access](Options& o, const OptionValue& v) {
          access(o) = static_cast<M>(std::get<double>(v));
        });
  }

  /// An integral member (int, long long, std::size_t, ...).
  template <class Access>
  OptionTable& integer(std::string name, std::string help, Access access, Range range = {}) {
    using M = Member<Access>;
    static_assert(std::is_integral_v<M> && !std::is_same_v<M, bool>,
                  "integer(): the member must be an integer");
    return custom(
        option_spec(std::move(name), OptionType::integer, std::move(help), range),
        [access](const Options& o) -> OptionValue { return static_cast<long long>(access(o)); },
        [access](Options& o, const OptionValue& v) {
          access(o) = static_cast<M>(std::get<long long>(v));
        });
  }

  /// A bool member.
  template <class Access>
  OptionTable& boolean(std::string name, std::string help, Access access) {
    static_assert(std::is_same_v<Member<Access>, bool>, "boolean(): the member must be a bool");
    return custom(
        option_spec(std::move(name), OptionType::boolean, std::move(help)),
        [access](const Options& o) -> OptionValue { return access(o); },
        [access](Options& o, const OptionValue& v) { access(o) = std::get<bool>(v); });
  }

  /// A std::string member.
  template <class Access>
  OptionTable& text(std::string name, std::string help, Access access) {
    static_assert(std::is_same_v<Member<Access>, std::string>,
                  "text(): the member must be a string");
    return custom(
        option_spec(std::move(name), OptionType::text, std::move(help)),
        [access](const Options& o) -> OptionValue { return access(o); },
        [access](Options& o, const OptionValue& v) { access(o) = std::get<std::string>(v); });
  }

  /// A member of any type with one name per value (an enum, or a bool such as hard/soft).
  template <class Access, class E>
  OptionTable& choice(std::string name, std::string help, Access access, Choices<E> choices) {
    static_assert(std::is_same_v<Member<Access>, E>,
                  "choice(): the member must be of the choices' type");
    const std::string what = stage_ + ": option '" + name + "'";
    OptionSpec s =
        option_spec(std::move(name), OptionType::choice, std::move(help), {}, names_of(choices));
    return custom(
        std::move(s),
        [access, choices, what](const Options& o) -> OptionValue {
          return choice_name(choices, access(o), what);
        },
        [access, choices, what](Options& o, const OptionValue& v) {
          access(o) = choice_value(choices, std::get<std::string>(v), what);
        });
  }

  /// A std::optional<E> member whose empty value is the choice `unset` (e.g. scheme "auto").
  template <class Access, class E>
  OptionTable& optional_choice(std::string name, std::string help, Access access, std::string unset,
                               Choices<E> choices) {
    static_assert(std::is_same_v<Member<Access>, std::optional<E>>,
                  "optional_choice(): the member must be a std::optional of the choices' type");
    const std::string what = stage_ + ": option '" + name + "'";
    std::vector<std::string> names = names_of(choices);
    names.insert(names.begin(), unset);
    OptionSpec s = option_spec(std::move(name), OptionType::choice, std::move(help), {}, names);
    return custom(
        std::move(s),
        [access, choices, unset, what](const Options& o) -> OptionValue {
          const std::optional<E>& v = access(o);
          return v ? choice_name(choices, *v, what) : unset;
        },
        [access, choices, unset, what](Options& o, const OptionValue& v) {
          const std::string& s = std::get<std::string>(v);
          if (s == unset)
            access(o).reset();
          else
            access(o) = choice_value(choices, s, what);
        });
  }

  /// Any other binding: `get` reads the option's value from the struct (also its default,
  /// from a default-constructed Options), `set` writes it (empty: `finish` does).
  OptionTable& custom(OptionSpec spec, Get get, Set set) {
    if (find(spec.name))
      throw InvalidArgument("internal: " + stage_ + ": option '" + spec.name + "' bound twice");
    spec.default_value = get(Options{});
    entries_.push_back({std::move(spec), std::move(get), std::move(set)});
    return *this;
  }

  /// The stage's default of `name` differs from the options struct's (the library's):
  /// `reason` says why; the test of the tables lists these.
  OptionTable& stage_default(std::string_view name, OptionValue value, std::string reason) {
    Entry* e = find(name);
    if (!e)
      throw InvalidArgument("internal: " + stage_ + ": no option '" + std::string(name) + "'");
    e->spec.default_value = std::move(value);
    stage_defaults_.emplace_back(std::string(name), std::move(reason));
    return *this;
  }

  OptionTable& finish(Finish f) {
    finish_ = std::move(f);
    return *this;
  }

  [[nodiscard]] const std::string& stage() const { return stage_; }

  [[nodiscard]] std::vector<OptionSpec> specs() const {
    std::vector<OptionSpec> out;
    for (const Entry& e : entries_) out.push_back(e.spec);
    return out;
  }

  /// The options whose stage default is not the options struct's: (name, reason).
  [[nodiscard]] const std::vector<std::pair<std::string, std::string>>& stage_defaults() const {
    return stage_defaults_;
  }

  /// Options from `given` (validated or not; missing options take the defaults).
  [[nodiscard]] Options from(const StageOptions& given) const {
    const std::string where = stage_ + ": ";
    for (const auto& [name, value] : given)
      if (!find(name))
        throw InvalidArgument(where + "unknown option '" + name +
                              "' (accepted: " + join_names(names()) + ")");
    StageOptions checked;
    for (const Entry& e : entries_) {
      const auto it = given.find(e.spec.name);
      checked[e.spec.name] =
          check_value(e.spec, it == given.end() ? e.spec.default_value : it->second, where);
    }
    Options o;
    for (const Entry& e : entries_)
      if (e.set) e.set(o, checked.at(e.spec.name));
    if (finish_) finish_(o, checked);
    return o;
  }

  /// Every bound option's value in `o`.
  [[nodiscard]] StageOptions to(const Options& o) const {
    StageOptions out;
    for (const Entry& e : entries_) out[e.spec.name] = e.get(o);
    return out;
  }

  /// One option's value in `o`; throws InvalidArgument for an unknown name.
  [[nodiscard]] OptionValue value(const Options& o, std::string_view name) const {
    const Entry* e = find(name);
    if (!e) throw InvalidArgument(stage_ + ": unknown option '" + std::string(name) + "'");
    return e->get(o);
  }

  /// Whether every bound option has the same value in `a` and `b` (what the stage sees).
  [[nodiscard]] bool equal(const Options& a, const Options& b) const { return to(a) == to(b); }

 private:
  template <class Access>
  using Member = std::remove_cvref_t<std::invoke_result_t<Access, Options&>>;

  struct Entry {
    OptionSpec spec;
    Get get;
    Set set;
  };

  template <class E>
  static std::vector<std::string> names_of(const Choices<E>& choices) {
    std::vector<std::string> names;
    for (const auto& c : choices) names.push_back(c.first);
    return names;
  }

  [[nodiscard]] std::vector<std::string> names() const {
    std::vector<std::string> n;
    for (const Entry& e : entries_) n.push_back(e.spec.name);
    return n;
  }

  Entry* find(std::string_view name) {
    for (Entry& e : entries_)
      if (e.spec.name == name) return &e;
    return nullptr;
  }
  [[nodiscard]] const Entry* find(std::string_view name) const {
    for (const Entry& e : entries_)
      if (e.spec.name == name) return &e;
    return nullptr;
  }

  std::string stage_;
  std::vector<Entry> entries_;
  std::vector<std::pair<std::string, std::string>> stage_defaults_;
  Finish finish_;
};

}  // namespace fairmesh::detail
