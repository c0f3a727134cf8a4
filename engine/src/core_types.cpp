// Small definitions behind the public headers: JSON text of messages, parameter checks, contracts.
#include <sgflow/engine.hpp>

#include "json_arrays.hpp"

#include <charconv>
#include <filesystem>
#include <cmath>
#include <cstdio>
#include <limits>

namespace sgflow {

namespace detail {
namespace {
thread_local std::size_t t_json_array_summary_limit = kJsonArraySummaryLimit;
}
std::size_t json_array_summary_limit() noexcept { return t_json_array_summary_limit; }
JsonFullArrays::JsonFullArrays() noexcept : previous_(t_json_array_summary_limit) {
  t_json_array_summary_limit = std::numeric_limits<std::size_t>::max();
}
JsonFullArrays::~JsonFullArrays() { t_json_array_summary_limit = previous_; }

void append_json_string(std::string& out, std::string_view text) {
  out += '"';
  for (const char c : text) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof buffer, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
          out += buffer;
        } else {
          out += c;
        }
    }
  }
  out += '"';
}

namespace {
template <class F>
void append_shortest(std::string& out, F v) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buffer[32];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  out.append(buffer, ec == std::errc() ? end : buffer);
}
}  // namespace

void append_json_number(std::string& out, double v) { append_shortest(out, v); }
void append_json_number(std::string& out, float v) { append_shortest(out, v); }
}  // namespace detail

std::string Packet::to_json() const {
  std::string out;
  if (type != nullptr && payload != nullptr) type->to_json(payload.get(), out);
  else out = "null";
  return out;
}

std::string_view param_type_name(ParamType type) {
  switch (type) {
    case ParamType::kBool: return "bool";
    case ParamType::kInt: return "int";
    case ParamType::kReal: return "real";
    case ParamType::kString: return "string";
    case ParamType::kIntList: return "int[]";
    case ParamType::kRealList: return "real[]";
    case ParamType::kStringList: return "string[]";
  }
  return "?";
}

namespace {
std::string format_number(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 1e15) return std::to_string(static_cast<long long>(v));
  std::string out;
  detail::append_json_number(out, v);
  return out;
}
}  // namespace

namespace {
struct ParamFormatter {
  std::string operator()(bool v) const { return v ? "true" : "false"; }
  std::string operator()(std::int64_t v) const { return std::to_string(v); }
  std::string operator()(double v) const { return format_number(v); }
  std::string operator()(const std::string& v) const {
    std::string out;
    detail::append_json_string(out, v);
    return out;
  }
  template <class T>
  std::string operator()(const std::vector<T>& v) const {
    std::string out = "[";
    for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + (*this)(v[i]);
    return out + "]";
  }
};
}  // namespace

std::string format_param(const ParamValue& value) { return std::visit(ParamFormatter{}, value); }

std::string ParamSpec::check(const ParamValue& value) const {
  auto in_range = [&](double v) -> std::string {
    if (min && max && (v < *min || v > *max)) return "must be in [" + format_number(*min) + ", " + format_number(*max) + "]";
    if (min && !max && v < *min) return "must be at least " + format_number(*min);
    if (max && !min && v > *max) return "must be at most " + format_number(*max);
    return {};
  };
  if (const auto* i = std::get_if<std::int64_t>(&value)) return in_range(static_cast<double>(*i));
  if (const auto* d = std::get_if<double>(&value)) return in_range(*d);
  if (const auto* s = std::get_if<std::string>(&value)) {
    if (!choices.empty() && std::find(choices.begin(), choices.end(), *s) == choices.end()) {
      std::string all;
      for (const auto& c : choices) all += (all.empty() ? "" : ", ") + c;
      return "must be one of " + all;
    }
    return {};
  }
  if (const auto* il = std::get_if<std::vector<std::int64_t>>(&value)) {
    for (auto v : *il) if (auto why = in_range(static_cast<double>(v)); !why.empty()) return "every element " + why;
  }
  if (const auto* dl = std::get_if<std::vector<double>>(&value)) {
    for (auto v : *dl) if (auto why = in_range(v); !why.empty()) return "every element " + why;
  }
  return {};
}

const ParamValue& Params::value(std::string_view name) const {
  auto it = values_.find(name);
  if (it == values_.end()) throw std::invalid_argument("no parameter '" + std::string(name) + "'");
  return it->second;
}

std::string Params::input_path(std::string_view name) const {
  const std::string& given = get<std::string>(name);
  if (given.empty() || base_dir_.empty() || std::filesystem::path(given).is_absolute()) return given;
  const std::filesystem::path beside = std::filesystem::path(base_dir_) / given;
  std::error_code ec;
  if (std::filesystem::exists(beside, ec)) return beside.lexically_normal().string();
  return given;
}

namespace {
template <class T>
const T* find_named(const std::vector<T>& items, std::string_view name) {
  for (const auto& item : items) {
    if (item.name == name) return &item;
  }
  return nullptr;
}
}  // namespace

const PortSpec* Contract::find_input(std::string_view name) const { return find_named(inputs, name); }
const PortSpec* Contract::find_output(std::string_view name) const { return find_named(outputs, name); }
const ParamSpec* Contract::find_param(std::string_view name) const { return find_named(params, name); }

Context::~Context() = default;
Stage::~Stage() = default;
Status Stage::open(const Params&) { return Status::ok(); }
void Stage::close() {}

std::string Diagnostic::str() const {
  // A problem of a command-line option ("--set") whose message already starts with the option: once.
  if (line <= 0 && !file.empty() && message.size() > file.size() && message.compare(0, file.size(), file) == 0 &&
      message[file.size()] == ' ') {
    return message;
  }
  std::string out = file;
  if (line > 0) out += ":" + std::to_string(line) + ":" + std::to_string(column);
  return out + ": " + message;
}

namespace {
std::string summarize(const std::vector<Diagnostic>& diagnostics) {
  std::string out;
  for (const auto& d : diagnostics) out += d.str() + "\n";
  return out;
}
}  // namespace

ValidationError::ValidationError(std::vector<Diagnostic> diagnostics)
    : std::runtime_error(summarize(diagnostics)), diagnostics_(std::move(diagnostics)) {}

}  // namespace sgflow
