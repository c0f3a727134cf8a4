// sgflow/stage.hpp: the stage SDK.
//
// A stage declares a static contract (ports, parameters, docs) and implements a lifecycle:
//   open(params) -> process(ctx)* -> close()
// The engine validates whole graphs from contracts alone, without constructing any stage.
//
// Parameters are named once: a settings struct holds their values and defaults, and one bind function
// (sgflow::ParamBinder, params.hpp) names each field's parameter, its doc and its range. contract()
// declares what it binds and open() reads by it, so the two cannot disagree:
//
//   class Repeat : public sgflow::Stage {
//    public:
//     struct Settings {
//       std::int64_t times = 2;
//       double gain = 1.0;
//       enum class Mode { kCopy, kSum } mode = Mode::kCopy;
//       std::string table;  // a file to read
//     };
//     static void bind(sgflow::ParamBinder<Settings>& b) {
//       b.param("times", &Settings::times, "copies of each value").range(1, 100);
//       b.param("gain", &Settings::gain, "factor applied to every copy").at_least(0);
//       b.choice("mode", &Settings::mode, {{"copy", Settings::Mode::kCopy}, {"sum", Settings::Mode::kSum}}, "copy or sum");
//       b.required_input_path("table", &Settings::table, "lookup table (beside the graph file)");
//     }
//     static sgflow::Contract contract() {
//       sgflow::Contract c("Repeats every value.");
//       ...ports...
//       sgflow::declare_params(c, &bind);          // specs: names, types, defaults (from Settings{}), ranges, docs
//       return c;
//     }
//     sgflow::Status open(const sgflow::Params& p) override {
//       settings_ = sgflow::read_params(p, &bind);  // every bound field, by the same names
//       return sgflow::Status::ok();
//     }
//    private:
//     Settings settings_;
//   };
//
// Besides param() (default from the field) there are required(), input_path() / required_input_path()
// (resolved beside the graph file, as Params::input_path), choice() (a string naming one of several
// values of the field: an enum, a bool) and group() (a member struct's own bind function, for options
// several stages share, e.g. an LLM endpoint). Field types: bool, any integer, float, double,
// std::string, std::vector of integers, reals or strings. A bound field may belong to a base of the
// settings struct, so a library's options struct can be bound in place. Contract::param() and
// Params::get() remain for a parameter declared by hand.
//
//   class Doubler : public sgflow::Stage {
//    public:
//     static constexpr sgflow::Input<sgflow::msg::Int> kIn{"in"};
//     static constexpr sgflow::Output<sgflow::msg::Int> kOut{"out"};
//     static sgflow::Contract contract() {
//       sgflow::Contract c("Doubles every value.");
//       c.input(kIn, "values to double");
//       c.output(kOut, "doubled values");
//       return c;
//     }
//     sgflow::Status process(sgflow::Context& ctx) override {
//       ctx.emit(kOut, sgflow::msg::Int{2 * ctx.get(kIn)->value});
//       return sgflow::Status::ok();
//     }
//   };
#pragma once

#include <sgflow/message.hpp>
#include <sgflow/params.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace sgflow {

/// The outcome of open() or process(). Expected outcomes are values; exceptions are caught too and
/// treated as errors, but never needed.
class Status {
 public:
  enum class Code { kOk, kStop, kWait, kError };

  static Status ok() { return Status(Code::kOk, {}); }
  /// Sources: the stream has ended; the stage is closed and end-of-stream flows downstream.
  static Status stop() { return Status(Code::kStop, {}); }
  /// Stages whose only inputs are feedback edges: do not fire again until a new message arrives.
  static Status wait() { return Status(Code::kWait, {}); }
  static Status error(std::string message) { return Status(Code::kError, std::move(message)); }

  Code code() const { return code_; }
  bool is_ok() const { return code_ == Code::kOk; }
  bool is_error() const { return code_ == Code::kError; }
  const std::string& message() const { return message_; }

 private:
  Status(Code code, std::string message) : code_(code), message_(std::move(message)) {}
  Code code_;
  std::string message_;
};

/// Marker type for ports that accept or forward any message type.
struct AnyMessage {};

/// Typed port constants: the name and the message type live in one place.
template <class T>
struct Input {
  std::string_view name;
};
template <class T>
struct Output {
  std::string_view name;
};

template <class T>
constexpr std::string_view port_type_name() {
  if constexpr (std::is_same_v<T, AnyMessage>) return kAnyType;
  else return MessageTraits<T>::name;
}
template <class T>
const TypeInfo* port_type_info() {
  if constexpr (std::is_same_v<T, AnyMessage>) return nullptr;
  else return &type_info<T>();
}

struct PortSpec {
  std::string name;
  std::string type;  ///< registered message type name, or "any"
  std::string doc;
  bool optional = false;  ///< inputs: may be left unconnected
  std::string type_from;  ///< outputs of type "any": carry the type connected to this input
  const TypeInfo* info = nullptr;  ///< the type's run-time description (null for "any")
};

/// What a stage type declares about itself. Built in a static `contract()` function.
class Contract {
 public:
  Contract() = default;
  explicit Contract(std::string doc) : doc(std::move(doc)) {}

  template <class T>
  Contract& input(const Input<T>& port, std::string doc_text) {
    inputs.push_back(PortSpec{std::string(port.name), std::string(port_type_name<T>()), std::move(doc_text), false, {}, port_type_info<T>()});
    return *this;
  }
  template <class T>
  Contract& optional_input(const Input<T>& port, std::string doc_text) {
    inputs.push_back(PortSpec{std::string(port.name), std::string(port_type_name<T>()), std::move(doc_text), true, {}, port_type_info<T>()});
    return *this;
  }
  template <class T>
  Contract& output(const Output<T>& port, std::string doc_text) {
    outputs.push_back(PortSpec{std::string(port.name), std::string(port_type_name<T>()), std::move(doc_text), false, {}, port_type_info<T>()});
    return *this;
  }
  /// An output of type "any" whose type is whatever is connected to input `input_name`.
  Contract& output_like(const Output<AnyMessage>& port, std::string_view input_name, std::string doc_text) {
    outputs.push_back(PortSpec{std::string(port.name), std::string(kAnyType), std::move(doc_text), false,
                               std::string(input_name), nullptr});
    return *this;
  }
  /// A parameter with a default value.
  template <class T>
  ParamSpec& param(std::string name, T default_value, std::string doc_text) {
    ParamSpec spec;
    spec.name = std::move(name);
    spec.type = param_type_of<T>();
    if constexpr (std::is_same_v<T, bool>) spec.default_value.emplace(std::in_place_type<bool>, default_value);
    else if constexpr (std::is_integral_v<T>) spec.default_value.emplace(std::in_place_type<std::int64_t>, static_cast<std::int64_t>(default_value));
    else if constexpr (std::is_floating_point_v<T>) spec.default_value.emplace(std::in_place_type<double>, static_cast<double>(default_value));
    else spec.default_value.emplace(std::in_place_type<T>, std::move(default_value));
    spec.doc = std::move(doc_text);
    return detail::push_param(params, std::move(spec));
  }
  ParamSpec& param(std::string name, const char* default_value, std::string doc_text) {
    return param<std::string>(std::move(name), std::string(default_value), std::move(doc_text));
  }
  /// A parameter the graph file must set.
  template <class T>
  ParamSpec& required_param(std::string name, std::string doc_text) {
    ParamSpec spec;
    spec.name = std::move(name);
    spec.type = param_type_of<T>();
    spec.doc = std::move(doc_text);
    return detail::push_param(params, std::move(spec));
  }
  /// The stage may run several firings at once (process() must then be thread-safe).
  Contract& set_reentrant(bool value = true) {
    reentrant = value;
    return *this;
  }

  const PortSpec* find_input(std::string_view name) const;
  const PortSpec* find_output(std::string_view name) const;
  const ParamSpec* find_param(std::string_view name) const;

  std::string doc;
  std::vector<PortSpec> inputs;
  std::vector<PortSpec> outputs;
  std::vector<ParamSpec> params;  ///< a name declared twice throws std::logic_error (the contract fails)
  bool reentrant = false;
};

/// Declares in `c` the parameters `bind` binds (ParamBinder, params.hpp), in its order, with defaults
/// from a default-constructed S and `doc_prefix` before each doc. In contract(): `sgflow::declare_params(c, &bind);`.
template <class S>
void declare_params(Contract& c, void (*bind)(ParamBinder<S>&), std::string doc_prefix = {}) {
  const S defaults{};
  ParamBinder<S> binder(c.params, defaults, std::move(doc_prefix));
  bind(binder);
}

/// What a stage sees while it fires: the inputs of this firing, where to emit, logging and counters.
class Context {
 public:
  virtual ~Context();

  /// The message on input `port` in this firing, or nullptr when there is none (an optional or
  /// feedback input with nothing pending, or an input whose type is not T).
  template <class T>
  std::shared_ptr<const T> get(const Input<T>& port) const {
    const Packet* p = packet(port.name);
    return p ? p->as<T>() : nullptr;
  }
  /// The packet (header + payload) on input `port`, or nullptr.
  virtual const Packet* packet(std::string_view port) const = 0;
  bool has(std::string_view port) const { return packet(port) != nullptr; }
  /// Under `sync: latest`: whether the message on `port` arrived for this firing (true) or is the
  /// most recent earlier one (false).
  virtual bool fresh(std::string_view port) const = 0;

  template <class T>
  void emit(const Output<T>& port, std::shared_ptr<const T> value) {
    emit_packet(port.name, make_packet<T>(std::move(value), default_header()));
  }
  template <class T>
  void emit(const Output<T>& port, T value) {
    emit_packet(port.name, make_packet<T>(std::move(value), default_header()));
  }
  /// Emits a packet as is (generic stages forward packets; the type is kept).
  virtual void emit_packet(std::string_view port, Packet packet) = 0;
  /// The header emit() gives new messages: this firing's sequence and episode, a fresh stamp for
  /// sources and the inputs' stamp otherwise, and this stage as origin.
  virtual Header default_header() const = 0;

  /// This firing's sequence number (sources: 0, 1, 2, ...; others: that of their inputs).
  virtual std::uint64_t sequence() const = 0;
  virtual const std::string& stage_id() const = 0;
  /// The id of the stage with index `origin` (Header::origin).
  virtual const std::string& stage_name(std::uint32_t origin) const = 0;

  virtual void log_info(std::string_view text) = 0;
  virtual void log_warn(std::string_view text) = 0;
  /// Adds to a named counter reported with the stage's statistics.
  virtual void count(std::string_view counter, std::int64_t delta = 1) = 0;
  /// True once the run is being stopped (SIGINT, an error elsewhere): long loops should return.
  virtual bool stop_requested() const = 0;
  /// Sources: do not fire again before `delay` has passed (rate control without holding a worker).
  virtual void fire_again_after(std::chrono::nanoseconds delay) = 0;
  /// A function any thread may call during the run to make this stage fire again after it returned
  /// Status::wait() (data arrived on a socket, a DDS reader, a device). A stage that asks for one waits
  /// on something outside the graph, so the engine never ends it for lack of work; it ends by
  /// returning Status::stop() (or when the run is stopped). Calls after the run has ended do nothing.
  virtual std::function<void()> waker() = 0;
  /// True in a --deterministic run (one worker, stable order): a stage whose output depends on something
  /// outside the graph (a model endpoint, a clock) should say so when it cannot be reproduced. Appended
  /// last, so plugins built against earlier headers keep their vtable.
  virtual bool deterministic() const = 0;
  /// This call's place among the stage's process() calls: 0, 1, 2, ... in the order the calls took their
  /// inputs, which is the order a reentrant stage's outputs leave in. A reentrant stage that keeps state
  /// (a simulator stepping its world) advances it in this order, whatever order its calls run in.
  /// Appended last, as deterministic() was.
  virtual std::uint64_t firing() const = 0;
};

/// Base class of every stage. One instance per stage in a graph.
class Stage {
 public:
  virtual ~Stage();
  virtual Status open(const Params& params);
  virtual Status process(Context& ctx) = 0;
  virtual void close();
};

}  // namespace sgflow
