// sgflow/message.hpp: immutable messages and their headers.
//
// A message travels as a Packet: a small header plus a shared_ptr<const void> to an immutable payload of
// a registered message type. Copying a Packet copies the header and bumps a reference count; fan-out to
// several consumers shares the payload. Types are identified by their registered name (and by
// std::type_index, which libstdc++ compares by name), never by the address of a type-info object, so the
// same type compares equal across plugin .so files built with hidden visibility.
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <typeindex>
#include <typeinfo>
#include <utility>

namespace eprosima::fastcdr {
class Cdr;
}

namespace sgflow {

/// Metadata every message carries.
struct Header {
  std::uint64_t sequence = 0;  ///< source firing number; non-sources inherit it from their inputs
  std::int64_t stamp_ns = 0;   ///< steady-clock time the source created the message (ns)
  std::uint32_t origin = 0;    ///< index of the stage that emitted it (Context::stage_name resolves it)
  std::uint64_t episode = 0;   ///< scene/episode the message belongs to
};

/// Registers a C++ type as a message type:  SGFLOW_MESSAGE_TYPE(my::Pose, "my.msg.Pose")
/// Put it at global namespace scope in the header that defines the type.
template <class T>
struct MessageTraits;  // specialised by SGFLOW_MESSAGE_TYPE

#define SGFLOW_MESSAGE_TYPE(Type, Name)                      \
  template <>                                                \
  struct sgflow::MessageTraits<Type> {                       \
    static constexpr std::string_view name = Name;           \
  }

/// The type name accepted by ports that take any message (writers, tees, throttles).
inline constexpr std::string_view kAnyType = "any";

/// Run-time description of a message type. One instance exists per type per .so; compare by name.
struct TypeInfo {
  std::string_view name;
  std::type_index index;
  /// Appends a JSON value for the payload to `out`. Types without a `write_json(const T&, std::string&)`
  /// overload (found by argument-dependent lookup) are written as {"type": name}.
  void (*to_json)(const void* payload, std::string& out);
  /// Schema types (schemas/idl, see sgflow/messages.hpp) also carry the hash of their definition and
  /// Fast CDR serialization, which is what lets an edge cross a process boundary. Null/0 otherwise.
  std::uint64_t hash = 0;
  std::size_t (*wire_size)(const void* payload) = nullptr;
  void (*wire_write)(const void* payload, eprosima::fastcdr::Cdr& cdr) = nullptr;
  std::shared_ptr<const void> (*wire_read)(eprosima::fastcdr::Cdr& cdr) = nullptr;
  /// Decodes into an existing payload of this type (made by wire_read, no longer shared), overwriting
  /// every member: a DDS reader reuses its receive buffers instead of allocating one per message.
  void (*wire_read_into)(void* payload, eprosima::fastcdr::Cdr& cdr) = nullptr;
};

namespace detail {
void append_json_string(std::string& out, std::string_view text);
void append_json_number(std::string& out, double value);  // shortest round-trip form; null if not finite
void append_json_number(std::string& out, float value);
template <class T>
void to_json_thunk(const void* payload, std::string& out) {
  const T& value = *static_cast<const T*>(payload);
  if constexpr (requires(std::string& s) { write_json(value, s); }) {
    write_json(value, out);
  } else {
    out += "{\"type\":";
    append_json_string(out, MessageTraits<T>::name);
    out += '}';
  }
}
}  // namespace detail

namespace detail {
template <class T>
concept WireType = requires(const T& c, T& m, eprosima::fastcdr::Cdr& cdr) {
  { MessageTraits<T>::hash } -> std::convertible_to<std::uint64_t>;
  MessageTraits<T>::wire_size(c);
  MessageTraits<T>::wire_write(c, cdr);
  MessageTraits<T>::wire_read(m, cdr);
};
template <class T>
TypeInfo make_type_info() {
  TypeInfo info{MessageTraits<T>::name, std::type_index(typeid(T)), &to_json_thunk<T>};
  if constexpr (WireType<T>) {
    info.hash = MessageTraits<T>::hash;
    info.wire_size = [](const void* p) -> std::size_t { return MessageTraits<T>::wire_size(*static_cast<const T*>(p)); };
    info.wire_write = [](const void* p, eprosima::fastcdr::Cdr& cdr) { MessageTraits<T>::wire_write(*static_cast<const T*>(p), cdr); };
    info.wire_read = [](eprosima::fastcdr::Cdr& cdr) -> std::shared_ptr<const void> {
      auto value = std::make_shared<T>();
      MessageTraits<T>::wire_read(*value, cdr);
      return value;
    };
    info.wire_read_into = [](void* p, eprosima::fastcdr::Cdr& cdr) { MessageTraits<T>::wire_read(*static_cast<T*>(p), cdr); };
  }
  return info;
}
}  // namespace detail

template <class T>
const TypeInfo& type_info() {
  static const TypeInfo info = detail::make_type_info<T>();
  return info;
}

/// A header and a type-erased immutable payload.
struct Packet {
  Header header;
  std::shared_ptr<const void> payload;
  const TypeInfo* type = nullptr;

  bool empty() const { return payload == nullptr; }
  std::string_view type_name() const { return type ? type->name : std::string_view{}; }

  template <class T>
  bool holds() const {
    return type != nullptr && type->index == std::type_index(typeid(T));
  }
  /// The payload as T, or nullptr when the packet holds another type.
  template <class T>
  std::shared_ptr<const T> as() const {
    if (!holds<T>()) return nullptr;
    return std::static_pointer_cast<const T>(payload);
  }
  /// The payload written as JSON (see TypeInfo::to_json).
  std::string to_json() const;
};

template <class T>
Packet make_packet(std::shared_ptr<const T> value, Header header = {}) {
  return Packet{header, std::move(value), &type_info<T>()};
}
template <class T>
Packet make_packet(T value, Header header = {}) {
  return make_packet<T>(std::make_shared<const T>(std::move(value)), header);
}

}  // namespace sgflow
