// Internal: `sgflow run --record`: the scheduler hands every message emitted on a recorded port to the
// Recorder, whose own thread serializes it (the bytes a DDS edge carries: CDR encapsulation, the sgflow
// envelope with the header, then the message) and writes it to an MCAP file. Between them a bounded
// lock-free queue per worker (record_queue.hpp): policy block makes the emitting worker wait while its
// queue is full, drop counts what it refuses. Messages are written in the order they were emitted.
#pragma once

#include "graph_model.hpp"
#include "mcap.hpp"
#include "record_queue.hpp"

#include <sgflow/engine.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace sgflow::detail {

class Recorder {
 public:
  /// Opens the file and decides the recorded ports; throws std::runtime_error (a bad edge name, a type
  /// that cannot be serialized, a file that cannot be created). `producers`: the workers that call
  /// record() (each gets its own queue of options.record_queue messages).
  Recorder(const GraphModel& model, const RunOptions& options, std::size_t producers);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// Per stage of the model, per output port: the channel of that port, or -1 when it is not recorded.
  const std::vector<std::vector<int>>& channels() const { return port_channel_; }
  /// From worker `producer` (< producers, one thread each; any other value: a thread that is not a
  /// worker, through a shared queue behind a mutex): records `packet` on `channel` (blocks while that
  /// queue is full under policy block).
  void record(std::size_t producer, int channel, const Packet& packet) {
    queue_.push(producer, Item{channel, packet});
  }
  /// Once no thread calls record() any more: drains the queues, writes the summary and closes the file;
  /// the first error of the writer thread, if any, is returned (and ends recording early; the run
  /// itself goes on).
  std::string close();

  std::uint64_t written() const { return written_; }
  std::uint64_t dropped() const { return queue_.dropped(); }
  std::uint64_t file_bytes() const { return file_bytes_; }
  const std::string& path() const { return path_; }

 private:
  struct Channel {
    std::string topic;
    const TypeInfo* type = nullptr;  // null until the first message on an "any" port
    std::uint16_t mcap_id = 0;       // 0 until defined in the writer
    std::uint16_t view_id = 0;       // its foxglove::CompressedImage channel (record viewer foxglove), or 0
    std::uint64_t edge_sequence = 0;
    bool unrecordable = false;
    bool view_failed = false;        // warned once: its images are not in the view
  };
  /// The Foxglove view library (lib/sgflow/viewers/libsgflow_foxglove.so), when a run asks for it.
  struct View {
    std::vector<std::string> types;
    const char* (*jpeg)(const Packet&, int, std::vector<unsigned char>&, std::string&) = nullptr;
    std::uint16_t schema_id = 0;
    std::vector<unsigned char> jpeg_buffer;
    std::string frame_id;
  };
  void write_view(Channel& ch, const Packet& packet, std::uint64_t log_time);
  struct Item {
    int channel = -1;
    Packet packet;
  };
  void writer_main();
  void write(Item& item);
  bool define(Channel& ch, const TypeInfo* type);

  std::string path_, graph_name_, run_id_;
  std::vector<std::vector<int>> port_channel_;
  std::vector<Channel> channels_;
  std::map<std::string, std::uint16_t> schema_ids_;
  McapWriter writer_;

  RecordQueue<Item> queue_;
  std::thread thread_;
  std::uint64_t written_ = 0;
  std::uint64_t file_bytes_ = 0;
  std::string error_;  // the writer thread's until close() has joined it
  std::vector<char> buffer_;
  std::unique_ptr<View> view_;
  std::function<void(std::string_view)> log_;
  bool quiet_ = false;
};

/// The bytes a recorded message (and a DDS edge sample) is: CDR encapsulation, the envelope with
/// `edge_sequence` and the header, then the payload through TypeInfo::wire_write. Fills `buffer` and
/// returns the size used. The packet's type must have a wire format.
std::size_t serialize_recorded(const Packet& packet, std::uint64_t edge_sequence, std::vector<char>& buffer);
/// The same bytes serialized in place into `writer`'s open chunk as a message of `channel_id` (log time
/// = publish time = the header stamp, 0 when negative; MCAP sequence = the header's low 32 bits): what
/// the recorder does for every message, without a copy through a buffer.
void write_recorded(McapWriter& writer, std::uint16_t channel_id, const Packet& packet, std::uint64_t edge_sequence);

/// Reading a recording back. Throws McapError naming the channel when a channel was not written by a
/// compatible sgflow: message encoding not cdr, no schema, a schema encoding other than omgidl, a type
/// this build does not define, or an IDL hash that differs from this build's (other schemas/idl).
void check_recorded_channel(const McapChannelInfo& channel, const McapSchemaInfo* schema);

/// One recorded message decoded: its sgflow header, its edge sequence and the payload as `type`
/// (through TypeInfo::wire_read). Throws McapError naming the channel when the bytes do not decode.
struct RecordedMessage {
  Packet packet;
  std::uint64_t edge_sequence = 0;
};
RecordedMessage decode_recorded(const McapMessageView& message, const TypeInfo& type);

/// Channels the recorder adds for viewers (`record viewer foxglove`): metadata `sgflow.view` names the
/// view's schema, `sgflow.view_of` the recorded channel they show. Replays and checks leave them out.
bool is_view_channel(const McapChannelInfo& channel);
inline constexpr const char* kFoxgloveImageSchema = "foxglove::CompressedImage";

/// A foxglove::CompressedImage message of a view channel, decoded (`record cat`).
struct CompressedImage {
  std::uint32_t sec = 0, nsec = 0;
  std::string frame_id, format;
  std::vector<std::uint8_t> data;
};
CompressedImage decode_compressed_image(const McapMessageView& message);

/// The header stamp of a recorded message, read from its envelope alone (the log time is that stamp
/// clamped at 0, since MCAP's log times are unsigned). Throws McapError naming the channel when the
/// message is too short for an envelope.
std::int64_t recorded_stamp(const McapMessageView& message);

}  // namespace sgflow::detail
