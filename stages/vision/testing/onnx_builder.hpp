// Test support: writes small ONNX models (protobuf wire format, by hand) so that the ONNX paths of the
// detector and 2DSGG families are tested on models whose outputs the tests know, with no Python or
// protobuf compiler at build time. Only what those models need: float and int64 initializers, Conv,
// Add, Reshape, Gemm; static or symbolic dimensions.
#pragma once

#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <variant>
#include <vector>

namespace sgflow::testing::onnx {

class Writer {
 public:
  void varint(std::uint64_t v) {
    while (v >= 0x80) {
      out.push_back(static_cast<char>((v & 0x7F) | 0x80));
      v >>= 7;
    }
    out.push_back(static_cast<char>(v));
  }
  void key(int field, int wire) { varint(static_cast<std::uint64_t>(field) << 3 | static_cast<std::uint64_t>(wire)); }
  void integer(int field, std::int64_t v) {
    key(field, 0);
    varint(static_cast<std::uint64_t>(v));
  }
  void bytes(int field, const std::string& b) {
    key(field, 2);
    varint(b.size());
    out += b;
  }
  void real(int field, float v) {
    key(field, 5);
    char b[4];
    std::memcpy(b, &v, 4);
    out.append(b, 4);
  }
  std::string out;
};

struct Tensor {
  std::string name;
  std::vector<std::int64_t> dims;
  std::vector<float> floats;        // data_type FLOAT, or
  std::vector<std::int64_t> ints;   // data_type INT64
  [[nodiscard]] std::string encode() const {
    Writer w;
    for (const auto d : dims) w.integer(1, d);
    w.integer(2, ints.empty() ? 1 : 7);
    w.bytes(8, name);
    std::string raw;
    if (ints.empty()) raw.assign(reinterpret_cast<const char*>(floats.data()), floats.size() * sizeof(float));
    else raw.assign(reinterpret_cast<const char*>(ints.data()), ints.size() * sizeof(std::int64_t));
    w.bytes(9, raw);
    return w.out;
  }
};

struct Attribute {
  std::string name;
  std::variant<std::int64_t, float, std::vector<std::int64_t>> value;
  [[nodiscard]] std::string encode() const {
    Writer w;
    w.bytes(1, name);
    if (const auto* i = std::get_if<std::int64_t>(&value)) {
      w.integer(3, *i);
      w.integer(20, 2);
    } else if (const auto* f = std::get_if<float>(&value)) {
      w.real(2, *f);
      w.integer(20, 1);
    } else {
      for (const auto v : std::get<std::vector<std::int64_t>>(value)) w.integer(8, v);
      w.integer(20, 7);
    }
    return w.out;
  }
};

struct Node {
  std::string op;
  std::vector<std::string> inputs, outputs;
  std::vector<Attribute> attributes;
  [[nodiscard]] std::string encode() const {
    Writer w;
    for (const auto& i : inputs) w.bytes(1, i);
    for (const auto& o : outputs) w.bytes(2, o);
    w.bytes(3, outputs.front() + "_node");
    w.bytes(4, op);
    for (const auto& a : attributes) w.bytes(5, a.encode());
    return w.out;
  }
};

/// A float tensor value: dims > 0 are fixed, dims == -1 are symbolic ("N").
inline std::string value_info(const std::string& name, const std::vector<std::int64_t>& dims) {
  Writer shape;
  for (const auto d : dims) {
    Writer dim;
    if (d >= 0) dim.integer(1, d);
    else dim.bytes(2, "N");
    shape.bytes(1, dim.out);
  }
  Writer tensor;
  tensor.integer(1, 1);
  tensor.bytes(2, shape.out);
  Writer type;
  type.bytes(1, tensor.out);
  Writer v;
  v.bytes(1, name);
  v.bytes(2, type.out);
  return v.out;
}

struct Model {
  std::vector<Node> nodes;
  std::vector<Tensor> initializers;
  std::string input_name, output_name;
  std::vector<std::int64_t> input_dims, output_dims;
  [[nodiscard]] std::string encode() const {
    Writer g;
    for (const auto& n : nodes) g.bytes(1, n.encode());
    g.bytes(2, "sgflow_test_graph");
    for (const auto& t : initializers) g.bytes(5, t.encode());
    g.bytes(11, value_info(input_name, input_dims));
    g.bytes(12, value_info(output_name, output_dims));
    Writer opset;
    opset.bytes(1, "");
    opset.integer(2, 12);
    Writer m;
    m.integer(1, 7);
    m.bytes(2, "sgflow-tests");
    m.bytes(7, g.out);
    m.bytes(8, opset.out);
    return m.out;
  }
  void save(const std::string& path) const { std::ofstream(path, std::ios::binary) << encode(); }
};

}  // namespace sgflow::testing::onnx
