// sgflow/params.hpp: typed stage parameters with defaults, ranges and documentation, and ParamBinder,
// which names each parameter once for the contract and for open() (see stage.hpp).
#pragma once

#include <charconv>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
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

namespace detail {
/// Appends `spec` to `specs`; a name already there is a bug in the contract, reported when it is built.
inline ParamSpec& push_param(std::vector<ParamSpec>& specs, ParamSpec spec) {
  for (const auto& s : specs) {
    if (s.name == spec.name) throw std::logic_error("parameter '" + spec.name + "' is declared twice");
  }
  specs.push_back(std::move(spec));
  return specs.back();
}
}  // namespace detail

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

namespace detail {
template <class T>
struct is_vector : std::false_type {};
template <class T, class A>
struct is_vector<std::vector<T, A>> : std::true_type {};

/// The parameter type of a settings field: bool; any other integer; float or double; std::string; a
/// std::vector of integers, of floating-point numbers or of strings.
template <class M>
constexpr ParamType field_param_type() {
  if constexpr (std::is_same_v<M, bool>) {
    return ParamType::kBool;
  } else if constexpr (std::is_integral_v<M>) {
    return ParamType::kInt;
  } else if constexpr (std::is_floating_point_v<M>) {
    return ParamType::kReal;
  } else if constexpr (std::is_same_v<M, std::string>) {
    return ParamType::kString;
  } else if constexpr (is_vector<M>::value) {
    using E = typename M::value_type;
    if constexpr (std::is_same_v<E, std::string>) return ParamType::kStringList;
    else if constexpr (std::is_integral_v<E> && !std::is_same_v<E, bool>) return ParamType::kIntList;
    else if constexpr (std::is_floating_point_v<E>) return ParamType::kRealList;
    else static_assert(sizeof(E) == 0, "a list parameter's field must be a std::vector of integers, reals or strings");
  } else {
    static_assert(sizeof(M) == 0, "a parameter's field must be bool, an integer, float, double, std::string or a std::vector of them");
  }
}

template <class I>
std::int64_t int_default(std::string_view name, I v) {
  if (!std::in_range<std::int64_t>(v)) throw std::logic_error("parameter '" + std::string(name) + "': its default does not fit an int");
  return static_cast<std::int64_t>(v);
}
/// A float default as the shortest decimal that reads back as it (0.1f is documented as 0.1, not
/// 0.10000000149011612).
template <class F>
double real_default(F v) {
  if constexpr (std::is_same_v<F, float>) {
    char text[32];
    const auto end = std::to_chars(text, text + sizeof text, v).ptr;
    double wide = v;
    std::from_chars(text, end, wide);
    return wide;
  } else {
    return static_cast<double>(v);
  }
}

/// A field's value as a parameter's default.
template <class M>
ParamValue default_of(std::string_view name, const M& v) {
  if constexpr (std::is_same_v<M, bool> || std::is_same_v<M, std::string> || std::is_same_v<M, std::vector<std::string>>) {
    return ParamValue(v);
  } else if constexpr (std::is_integral_v<M>) {
    return ParamValue(int_default(name, v));
  } else if constexpr (std::is_floating_point_v<M>) {
    return ParamValue(real_default(v));
  } else if constexpr (field_param_type<M>() == ParamType::kIntList) {
    std::vector<std::int64_t> out;
    for (auto e : v) out.push_back(int_default(name, e));
    return ParamValue(std::move(out));
  } else {
    std::vector<double> out;
    for (auto e : v) out.push_back(real_default(e));
    return ParamValue(std::move(out));
  }
}

/// An int parameter's value as an integer field of type I; one the field cannot hold is refused (a
/// contract range usually rules it out before).
template <class I>
I int_field(std::string_view name, std::int64_t v) {
  if (!std::in_range<I>(v)) {
    throw std::out_of_range("parameter '" + std::string(name) + "' is " + std::to_string(v) + ", outside what its field holds [" +
                            std::to_string(std::numeric_limits<I>::min()) + ", " + std::to_string(std::numeric_limits<I>::max()) + "]");
  }
  return static_cast<I>(v);
}

/// Parameter `name` of `params` as a field of type M.
template <class M>
M field_of(const Params& params, std::string_view name) {
  if constexpr (std::is_same_v<M, bool> || std::is_floating_point_v<M> || std::is_same_v<M, std::string> ||
                std::is_same_v<M, std::vector<std::string>>) {
    return params.get<M>(name);
  } else if constexpr (std::is_integral_v<M>) {
    return int_field<M>(name, params.get<std::int64_t>(name));
  } else if constexpr (field_param_type<M>() == ParamType::kIntList) {
    M out;
    for (auto e : params.get<std::vector<std::int64_t>>(name)) out.push_back(int_field<typename M::value_type>(name, e));
    return out;
  } else {
    M out;
    for (auto e : params.get<std::vector<double>>(name)) out.push_back(static_cast<typename M::value_type>(e));
    return out;
  }
}
}  // namespace detail

/// Binds a stage's parameters to the fields of a settings struct S, so that each parameter is named once.
/// One bind function serves twice: sgflow::declare_params (stage.hpp) runs it to declare the parameters
/// in the contract, their defaults taken from a default-constructed S; sgflow::read_params runs it in
/// open() to fill an S from the validated Params, by the same names.
///
///   struct Settings { std::int64_t count = 10; double rate_hz = 0; std::string path; };
///   static void bind(sgflow::ParamBinder<Settings>& b) {
///     b.param("count", &Settings::count, "values to emit").range(0, 1e9);
///     b.param("rate_hz", &Settings::rate_hz, "emission rate (0: as fast as possible)").at_least(0);
///     b.required("path", &Settings::path, "file to read");
///   }
///
/// Fields: bool; any integer (read as int, refused when the value does not fit the field); float or
/// double; std::string; std::vector of integers, reals or strings. A field may belong to a base of S, so
/// a library's options struct can be bound as it is. A bind function declares the same parameters in the
/// same order every time it runs (no branching on run-time values); naming a parameter twice makes the
/// contract throw.
template <class S>
class ParamBinder {
 public:
  /// Narrows the parameter just bound; does nothing while reading. Use it in the same statement.
  class Spec {
   public:
    explicit Spec(ParamSpec* spec) : spec_(spec) {}
    /// Inclusive; for lists, every element.
    Spec& range(double lo, double hi) {
      if (spec_ != nullptr) spec_->range(lo, hi);
      return *this;
    }
    Spec& at_least(double lo) {
      if (spec_ != nullptr) spec_->at_least(lo);
      return *this;
    }
    /// The values a string parameter may take (choice() maps them onto a field's values instead).
    Spec& one_of(std::vector<std::string> allowed) {
      if (spec_ != nullptr) spec_->one_of(std::move(allowed));
      return *this;
    }

   private:
    ParamSpec* spec_;
  };

  /// Declaring: appends to `specs`, with defaults from `defaults` and `doc_prefix` before each doc.
  ParamBinder(std::vector<ParamSpec>& specs, const S& defaults, std::string doc_prefix = {})
      : specs_(&specs), defaults_(&defaults), doc_prefix_(std::move(doc_prefix)) {}
  /// Reading: fills `out` from `params`.
  ParamBinder(const Params& params, S& out) : params_(&params), out_(&out) {}

  /// A parameter with the field's default value.
  template <class C, class M>
  Spec param(std::string name, M C::*field, std::string doc) {
    static_assert(std::is_base_of_v<C, S>, "the field must be a member of the settings struct or of one of its bases");
    if (specs_ != nullptr) {
      ParamValue default_value = detail::default_of(name, defaults_->*field);
      return declare(std::move(name), detail::field_param_type<M>(), std::move(default_value), std::move(doc));
    }
    out_->*field = detail::field_of<M>(*params_, name);
    return Spec(nullptr);
  }
  /// A parameter the graph file must set (the field's default is not used).
  template <class C, class M>
  Spec required(std::string name, M C::*field, std::string doc) {
    static_assert(std::is_base_of_v<C, S>, "the field must be a member of the settings struct or of one of its bases");
    if (specs_ != nullptr) return declare(std::move(name), detail::field_param_type<M>(), std::nullopt, std::move(doc));
    out_->*field = detail::field_of<M>(*params_, name);
    return Spec(nullptr);
  }
  /// A string parameter naming a file to read, resolved as Params::input_path does (beside the graph file
  /// first); "" stays "".
  template <class C>
  Spec input_path(std::string name, std::string C::*field, std::string doc) {
    static_assert(std::is_base_of_v<C, S>, "the field must be a member of the settings struct or of one of its bases");
    if (specs_ != nullptr) return declare(std::move(name), ParamType::kString, ParamValue(defaults_->*field), std::move(doc));
    out_->*field = params_->input_path(name);
    return Spec(nullptr);
  }
  /// As input_path(), one the graph file must set.
  template <class C>
  Spec required_input_path(std::string name, std::string C::*field, std::string doc) {
    static_assert(std::is_base_of_v<C, S>, "the field must be a member of the settings struct or of one of its bases");
    if (specs_ != nullptr) return declare(std::move(name), ParamType::kString, std::nullopt, std::move(doc));
    out_->*field = params_->input_path(name);
    return Spec(nullptr);
  }
  /// A string parameter that names one of `choices`; the field gets the value paired with the name (an
  /// enum, a bool, ...). The contract lists the names (one_of) and documents as default the name of the
  /// field's default value, which must be among them.
  template <class C, class M>
  Spec choice(std::string name, M C::*field, std::vector<std::pair<std::string, M>> choices, std::string doc) {
    static_assert(std::is_base_of_v<C, S>, "the field must be a member of the settings struct or of one of its bases");
    if (specs_ != nullptr) {
      std::vector<std::string> names;
      const std::string* default_name = nullptr;
      for (const auto& [n, v] : choices) {
        names.push_back(n);
        if (default_name == nullptr && v == defaults_->*field) default_name = &n;
      }
      if (default_name == nullptr) throw std::logic_error("parameter '" + name + "': its field's default is none of its choices");
      ParamValue default_value(*default_name);
      return declare(std::move(name), ParamType::kString, std::move(default_value), std::move(doc)).one_of(std::move(names));
    }
    const std::string given = params_->get<std::string>(name);
    for (const auto& [n, v] : choices) {
      if (n == given) {
        out_->*field = v;
        return Spec(nullptr);
      }
    }
    throw std::invalid_argument("parameter '" + name + "' is '" + given + "', none of its choices");
  }
  /// The parameters that `bind` binds to the fields of member `field` (options shared by several
  /// stages), in place; while declaring, `doc_prefix` goes before each of their docs.
  template <class C, class M>
  void group(M C::*field, void (*bind)(ParamBinder<M>&), std::string doc_prefix = {}) {
    static_assert(std::is_base_of_v<C, S>, "the field must be a member of the settings struct or of one of its bases");
    if (specs_ != nullptr) {
      ParamBinder<M> inner(*specs_, defaults_->*field, doc_prefix_ + doc_prefix);
      bind(inner);
    } else {
      ParamBinder<M> inner(*params_, out_->*field);
      bind(inner);
    }
  }
  /// The parameters that `bind` binds to the fields of B, a base of S (parameters several stages' settings
  /// share by deriving from one struct), in place.
  template <class B>
  void group(void (*bind)(ParamBinder<B>&), std::string doc_prefix = {}) {
    static_assert(std::is_base_of_v<B, S> && !std::is_same_v<B, S>, "group(bind): B must be a base of the settings struct");
    if (specs_ != nullptr) {
      ParamBinder<B> inner(*specs_, static_cast<const B&>(*defaults_), doc_prefix_ + doc_prefix);
      bind(inner);
    } else {
      ParamBinder<B> inner(*params_, static_cast<B&>(*out_));
      bind(inner);
    }
  }

 private:
  Spec declare(std::string name, ParamType type, std::optional<ParamValue> default_value, std::string doc) {
    ParamSpec spec;
    spec.name = std::move(name);
    spec.type = type;
    spec.default_value = std::move(default_value);
    spec.doc = doc_prefix_ + doc;
    return Spec(&detail::push_param(*specs_, std::move(spec)));
  }

  std::vector<ParamSpec>* specs_ = nullptr;  // declaring
  const S* defaults_ = nullptr;
  std::string doc_prefix_;
  const Params* params_ = nullptr;  // reading
  S* out_ = nullptr;
};

/// The settings `bind` reads from validated parameters, in open(): `settings_ = sgflow::read_params(p, &bind);`.
/// Fields `bind` does not bind keep S's defaults.
template <class S>
S read_params(const Params& params, void (*bind)(ParamBinder<S>&)) {
  S out{};
  ParamBinder<S> binder(params, out);
  bind(binder);
  return out;
}

}  // namespace sgflow
