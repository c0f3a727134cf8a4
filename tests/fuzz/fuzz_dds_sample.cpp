// DDS sample decoding: the encapsulation, the 40-byte envelope and the message in Fast CDR, as a reader
// of a crossing edge decodes it (decode_dds_sample). The first byte picks the message type among every
// type of schemas/idl. A bad sample must end in a std::exception (the reader counts it corrupt).
#include "fuzz_support.hpp"

#include "dds_transport.hpp"
#include "idl_schemas.hpp"

#include <sgflow/message.hpp>

#include <vector>

namespace sgflow::detail {
const TypeInfo* find_message_type(std::string_view name);  // generated (msg_types.cpp)
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sgflow::detail;
  if (size < 1) return 0;
  const sgflow::TypeInfo* type = find_message_type(kIdlSchemas[data[0] % kIdlSchemaCount].type);
  if (type == nullptr) __builtin_trap();
  std::vector<char> bytes(data + 1, data + size);  // exactly the sample: ASan sees any read past it
  DdsSample sample;
  try {
    decode_dds_sample(*type, bytes.data(), bytes.size(), sample);
    if (!sample.end_of_stream) {
      std::string json;
      type->to_json(sample.packet.payload.get(), json);
    }
  } catch (const std::exception&) {
  }
  return 0;
}
