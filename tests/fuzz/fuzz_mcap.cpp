// The MCAP reader of `sgflow record` / replay: scan_mcap over the file, each channel checked as a replay
// input (check_recorded_channel) and each message of a checked channel decoded (decode_recorded), then
// the strict scan a replay makes (scan_recording). A bad file must end in McapError.
#include "fuzz_support.hpp"

#include "mcap.hpp"
#include "recorder.hpp"
#include "replay.hpp"

#include <sgflow/message.hpp>

#include <set>

namespace sgflow::detail {
const TypeInfo* find_message_type(std::string_view name);  // generated (msg_types.cpp)
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sgflow::detail;
  const std::string path = sgflow::fuzz::write_input(sgflow::fuzz::text(data, size), ".mcap");
  std::map<std::uint16_t, const sgflow::TypeInfo*> types;
  try {
    (void)scan_mcap(
        path,
        [&](const McapChannelInfo& ch, const McapSchemaInfo* schema) {
          try {
            check_recorded_channel(ch, schema);
            types[ch.id] = find_message_type(ch.metadata.at("sgflow.type"));
          } catch (const McapError&) {
          }
        },
        [&](const McapMessageView& m) {
          const auto t = types.find(m.channel->id);
          if (t != types.end() && t->second != nullptr) {
            try {
              (void)decode_recorded(m, *t->second);
            } catch (const McapError&) {
            }
          }
          return true;
        });
  } catch (const McapError&) {
  }
  try {
    (void)scan_recording(path);
  } catch (const McapError&) {
  }
  return 0;
}
