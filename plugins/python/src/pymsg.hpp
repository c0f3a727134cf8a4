// Python views of sgflow messages (plugins/python). Every IDL type T is bound once, by code that
// schemas/sgflow_idlc.py --python generates, as the Python class of Msg<T>: a shared pointer to the
// message and a flag saying whether it may still change.
//
//  * A message a stage received (an input) or emitted is frozen: it is shared with other consumers, so
//    setting a field raises. Its numeric sequences (image bytes, depth) are read-only numpy views of the
//    message's own buffer: no copy, and the view keeps the message alive.
//  * A message made in Python (msg.Real(value=2)) or copied (m.copy()) is writable until it is emitted.
//    Setting a numeric sequence from a numpy array copies it once; reading one back gives a copy, since a
//    later assignment would move the buffer under a view.
//  * A nested struct is a view into its parent with the parent's flag: writing to it writes the parent.
//    The elements of a sequence of structs are views of a frozen message, and copies of a writable one
//    (assigning the field frees the old elements): change them and assign the list back.
#pragma once

#include <sgflow/message.hpp>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace sgflow::python {

namespace py = pybind11;

template <class T>
struct Msg {
  std::shared_ptr<const T> value;
  std::shared_ptr<bool> frozen;

  static Msg make() { return Msg{std::make_shared<T>(), std::make_shared<bool>(false)}; }
  static Msg view_of(std::shared_ptr<const T> v) { return Msg{std::move(v), std::make_shared<bool>(true)}; }
  const T& get() const { return *value; }
  T& mut() const;
  Msg copy() const { return Msg{std::make_shared<T>(*value), std::make_shared<bool>(false)}; }
};

/// Raises Python's AttributeError-like sgflow.ReadOnlyMessage for a frozen message.
[[noreturn]] void raise_read_only(std::string_view type_name);
/// Raises TypeError for an unknown constructor keyword.
[[noreturn]] void raise_unknown_field(std::string_view type_name, std::string_view field, std::string_view fields);

template <class T>
T& Msg<T>::mut() const {
  if (*frozen) raise_read_only(MessageTraits<T>::name);
  return const_cast<T&>(*value);
}

/// A member of a message as a view with the message's flag (the aliasing constructor keeps the
/// whole message alive).
template <class Sub, class T>
Msg<Sub> member_view(const Msg<T>& self, const Sub& member) {
  return Msg<Sub>{std::shared_ptr<const Sub>(self.value, &member), self.frozen};
}

/// The Msg<Sub> a Python object holds, or TypeError naming the field.
template <class Sub>
const Msg<Sub>& as_msg(py::handle v, std::string_view field) {
  try {
    return v.cast<const Msg<Sub>&>();
  } catch (const py::cast_error&) {
    throw py::type_error(std::string(field) + " takes a " + std::string(MessageTraits<Sub>::name) + ", not " +
                         std::string(py::str(py::type::of(v).attr("__name__"))));
  }
}

/// A field's value from Python, or TypeError naming the field and its IDL type (`Detection.view takes
/// unsigned long, not float`): pybind11's own message names neither.
template <class V>
V value_of(py::handle v, std::string_view field, std::string_view idl_type) {
  try {
    return v.cast<V>();
  } catch (const py::cast_error&) {
    throw py::type_error(std::string(field) + " takes " + std::string(idl_type) + ", not " +
                         std::string(py::str(py::type::of(v).attr("__name__"))));
  }
}

/// A numeric sequence: a read-only view of a frozen message's buffer, else a copy.
template <class E, class T>
py::array numeric_get(const Msg<T>& self, const std::vector<E>& v) {
  if (!*self.frozen) return py::array_t<E>(static_cast<py::ssize_t>(v.size()), v.data());
  auto* keep = new std::shared_ptr<const T>(self.value);
  py::capsule owner(keep, [](void* p) { delete static_cast<std::shared_ptr<const T>*>(p); });
  py::array_t<E> out(static_cast<py::ssize_t>(v.size()), v.data(), owner);
  py::detail::array_proxy(out.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return out;
}

/// Fills a numeric sequence from anything numpy reads as an array of numbers: one copy. Nothing is
/// converted silently: an integer field takes integers (or booleans) that fit it, so a float image in
/// [0, 1] assigned to `rgb` is refused instead of becoming black; a real field takes integers and reals,
/// not complex numbers, None or strings.
template <class E>
void numeric_set(std::vector<E>& out, py::handle v, std::string_view field) {
  if constexpr (sizeof(E) == 1) {
    if (PyBytes_Check(v.ptr()) || PyByteArray_Check(v.ptr())) {  // bytes as octets: numpy would make one string of them
      const std::string bytes = PyBytes_Check(v.ptr()) ? v.cast<std::string>() : py::bytes(v.cast<py::bytearray>()).cast<std::string>();
      out.assign(reinterpret_cast<const E*>(bytes.data()), reinterpret_cast<const E*>(bytes.data()) + bytes.size());
      return;
    }
  }
  const std::string name(field);
  py::array any;
  try {
    any = py::module_::import("numpy").attr("asarray")(v);
  } catch (const py::error_already_set&) {
    throw py::type_error(name + " takes a sequence of numbers");
  }
  const char kind = any.dtype().kind();
  const bool integral = kind == 'i' || kind == 'u' || kind == 'b';
  if constexpr (std::is_integral_v<E>) {
    if (!integral && !(kind == 'f' && any.size() == 0)) {
      throw py::type_error(name + " takes integers, not an array of dtype " + std::string(py::str(any.dtype())) +
                           " (convert it first, e.g. (a * 255).round().astype(numpy.uint8))");
    }
    if (any.size() > 0 && kind != 'b') {
      const auto lo = any.attr("min")().cast<long double>();
      const auto hi = any.attr("max")().cast<long double>();
      if (lo < static_cast<long double>(std::numeric_limits<E>::min()) || hi > static_cast<long double>(std::numeric_limits<E>::max())) {
        throw py::value_error(name + " takes values in [" + std::to_string(std::numeric_limits<E>::min()) + ", " +
                              std::to_string(std::numeric_limits<E>::max()) + "]; this array holds " +
                              std::string(py::str(any.attr("min")())) + " to " + std::string(py::str(any.attr("max")())));
      }
    }
  } else {
    if (!integral && kind != 'f') {
      throw py::type_error(name + " takes real numbers, not an array of dtype " + std::string(py::str(any.dtype())));
    }
  }
  auto a = py::array_t<E, py::array::c_style | py::array::forcecast>::ensure(any);
  if (!a) throw py::type_error(name + " takes a sequence of numbers");
  const E* data = a.data();
  out.assign(data, data + a.size());
}

/// A sequence of structs: views of the elements of a frozen message (nothing can move them), else
/// writable copies, since assigning the field would free elements a view still pointed to.
template <class Sub, class T>
py::list structs_get(const Msg<T>& self, const std::vector<Sub>& v) {
  py::list out;
  for (const Sub& e : v) out.append(py::cast(*self.frozen ? member_view<Sub>(self, e) : Msg<Sub>{std::make_shared<Sub>(e), std::make_shared<bool>(false)}));
  return out;
}

template <class Sub>
void structs_set(std::vector<Sub>& out, py::handle v, std::string_view field) {
  std::vector<Sub> values;
  for (py::handle e : py::iter(v)) values.push_back(as_msg<Sub>(e, field).get());
  out = std::move(values);
}

/// What the plugin knows of a message type: its Python class and the two conversions.
struct PyType {
  std::string name;  ///< "sgflow.msg.Real"
  const TypeInfo* info = nullptr;
  py::object cls;
  std::function<py::object(const Packet&)> to_python;  ///< a frozen view of the payload
  /// The payload of a Python message of this type (freezing it), or nullptr when `v` is another type.
  std::function<std::shared_ptr<const void>(py::handle v)> from_python;
};

void register_type(PyType type);
const PyType* find_type(std::string_view name);
/// The type of a Python message object, or nullptr.
const PyType* type_of(py::handle v);

/// The methods every message class has: copy(), to_json(), __repr__, __eq__, type_name, and its entry
/// in the type table.
template <class T>
void finish_class(py::class_<Msg<T>>& cls) {
  cls.def("copy", &Msg<T>::copy, "A writable deep copy.");
  cls.def_property_readonly("frozen", [](const Msg<T>& m) { return *m.frozen; }, "True once received or emitted (fields are then read-only).");
  cls.def("to_json", [](const Msg<T>& m) {
    std::string out;
    type_info<T>().to_json(m.value.get(), out);
    return out;
  }, "The message as the JSON the JSONL writer prints.");
  cls.def("__repr__", [](const Msg<T>& m) {
    std::string out(MessageTraits<T>::name);
    out += ' ';
    type_info<T>().to_json(m.value.get(), out);
    return out;
  });
  cls.def("__eq__", [](const Msg<T>& a, py::handle b) {
    if (!py::isinstance<Msg<T>>(b)) return false;
    std::string x, y;
    type_info<T>().to_json(a.value.get(), x);
    type_info<T>().to_json(b.cast<const Msg<T>&>().value.get(), y);
    return x == y;
  });
  cls.attr("__hash__") = py::none();
  cls.attr("type_name") = std::string(MessageTraits<T>::name);
  PyType t;
  t.name = std::string(MessageTraits<T>::name);
  t.info = &type_info<T>();
  t.cls = cls;
  t.to_python = [](const Packet& p) -> py::object { return py::cast(Msg<T>::view_of(p.as<T>())); };
  t.from_python = [](py::handle v) -> std::shared_ptr<const void> {
    if (!py::isinstance<Msg<T>>(v)) return nullptr;
    const auto& m = v.cast<const Msg<T>&>();
    *m.frozen = true;
    return m.value;
  };
  register_type(std::move(t));
}

/// Generated (schemas/sgflow_idlc.py --python): binds every message type into `m`.
void bind_messages(py::module_& m);

}  // namespace sgflow::python
