// sgflow/params.hpp: typed stage parameters with defaults, ranges and documentation.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

namespace sgflow {

enum class ParamType { kBool, kInt, kReal, kString, kIntList, kRealList, kStringList };

/// "bool", "int", "real", "string", "int[]", "real[]", "string[]".
std::string_view param_type_name(ParamType type);

using ParamValue = std::variant<bool, std::int64_t, double, std::string, std::vector<std::int64_t>,
                                std::vector<double>, std::vector<std::string>>;

/// The value written the way a YAML file would write it (`true`, `3`, `0.5`, `"text"`, `[1, 2]`).
std::string format_param(const ParamValue& value);

struct ParamSpec {
  std::string name;
  ParamType type = ParamType::kString;
  std::optional<ParamValue> default_value;  ///< none: the parameter is required
  std::optional<double> min;                ///< inclusive; for lists, applies to each element
  std::optional<double> max;
  std::vector<std::string> choices;  ///< allowed values of a string parameter (empty: any)
  std::string doc;

  bool required() const { return !default_value.has_value(); }
  ParamSpec& range(double lo, double hi) {
    min = lo;
    max = hi;
    return *this;
  }
  ParamSpec& at_least(double lo) {
    min = lo;
    return *this;
  }
  ParamSpec& one_of(std::vector<std::string> allowed) {
    choices = std::move(allowed);
    return *this;
  }
  /// Empty when `value` satisfies type, range and choices; else the reason ("must be in [0, 1]").
  std::string check(const ParamValue& value) const;
};

template <class T>
constexpr ParamType param_type_of() {
  if constexpr (std::is_same_v<T, bool>) return ParamType::kBool;
  else if constexpr (std::is_integral_v<T>) return ParamType::kInt;
  else if constexpr (std::is_floating_point_v<T>) return ParamType::kReal;
  else if constexpr (std::is_same_v<T, std::string>) return ParamType::kString;
  else if constexpr (std::is_same_v<T, std::vector<std::int64_t>>) return ParamType::kIntList;
  else if constexpr (std::is_same_v<T, std::vector<double>>) return ParamType::kRealList;
  else {
    static_assert(std::is_same_v<T, std::vector<std::string>>, "unsupported parameter type");
    return ParamType::kStringList;
  }
}

/// The validated parameters a stage receives in open(): every declared parameter is present (defaults
/// filled in), converted to its declared type.
class Params {
 public:
  Params() = default;
  explicit Params(std::map<std::string, ParamValue, std::less<>> values) : values_(std::move(values)) {}

  bool has(std::string_view name) const { return values_.find(name) != values_.end(); }

  /// A string parameter naming a file to read: an absolute path as is; a relative one against the
  /// directory of the graph file that set it when the file is there, else against the working directory.
  std::string input_path(std::string_view name) const;
  /// The directory of the graph file these parameters came from ("" outside a graph file).
  const std::string& base_dir() const { return base_dir_; }
  void set_base_dir(std::string dir) { base_dir_ = std::move(dir); }
  const ParamValue& value(std::string_view name) const;
  const std::map<std::string, ParamValue, std::less<>>& values() const { return values_; }

  template <class T>
  T get(std::string_view name) const {
    const ParamValue& v = value(name);
    if constexpr (std::is_same_v<T, bool>) {
      return checked<bool>(name, v);
    } else if constexpr (std::is_integral_v<T>) {
      return static_cast<T>(checked<std::int64_t>(name, v));
    } else if constexpr (std::is_floating_point_v<T>) {
      if (const auto* i = std::get_if<std::int64_t>(&v)) return static_cast<T>(*i);
      return static_cast<T>(checked<double>(name, v));
    } else {
      return checked<T>(name, v);
    }
  }

 private:
  template <class T>
  static const T& checked(std::string_view name, const ParamValue& v) {
    if (const T* p = std::get_if<T>(&v)) return *p;
    throw std::invalid_argument("parameter '" + std::string(name) + "' is not of type " +
                                std::string(param_type_name(param_type_of<T>())));
  }
  std::map<std::string, ParamValue, std::less<>> values_;
  std::string base_dir_;
};

}  // namespace sgflow
