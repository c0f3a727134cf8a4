// Internal: MCAP files (https://mcap.dev/spec), written from the specification: a writer that puts every
// message in chunks (zstd or uncompressed), each followed by its message indexes, and at close a
// summary (schemas, channels, statistics, chunk indexes) with summary offsets; and a reader that scans a
// file from the start, so a file whose writer was killed reads up to its last complete chunk.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <initializer_list>
#include <map>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace sgflow::detail {

inline constexpr char kMcapMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

/// CRC-32 (ISO-HDLC, as zlib): what MCAP's CRC fields hold.
std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0);

/// FNV-1a 64 of `text`, as 16 lower-case hex digits.
std::string fnv1a64_hex(std::string_view text);
std::string hex64(std::uint64_t value);

class McapWriter {
 public:
  enum class Compression { kNone, kZstd, kLz4 };
  McapWriter() = default;
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// Creates (truncates) `path` and writes the magic and the Header. Throws std::runtime_error.
  /// `background`: a full chunk is compressed, checksummed and written by a thread of the writer while
  /// the caller fills the next one (at most one chunk waits; a write error is thrown by the next
  /// flush_chunk or close); else by the caller.
  void open(const std::string& path, std::string_view profile, std::string_view library, Compression compression,
            std::size_t chunk_bytes, bool background = false);
  /// Schemas and channels are written into the chunk of their channel's first message (and the summary).
  std::uint16_t add_schema(std::string name, std::string encoding, std::string data);
  std::uint16_t add_channel(std::uint16_t schema_id, std::string topic, std::string message_encoding,
                            std::map<std::string, std::string> metadata);
  void add_message(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time, std::uint64_t publish_time,
                   const void* data, std::size_t size);
  /// A message serialized in place (no copy through a buffer): begin_message reserves `capacity` zeroed
  /// bytes for its data at the end of the open chunk and returns them (valid until the next call on the
  /// writer); end_message(size), size <= capacity, completes the record and may write the chunk.
  char* begin_message(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time, std::uint64_t publish_time,
                      std::size_t capacity);
  void end_message(std::size_t size);
  /// Takes back the message begin_message started (its serializer failed): the chunk is as before it.
  void abort_message();
  /// Writes the open chunk (if any) and its message indexes to the file.
  void flush_chunk();
  /// Flushes, then writes DataEnd, the summary, the summary offsets, the Footer and the magic.
  void close();
  bool is_open() const { return fd_ >= 0; }

  std::uint64_t messages() const { return message_count_; }
  std::uint64_t chunks() const { return chunk_count_; }
  std::uint64_t file_bytes() const { return offset_; }

 private:
  std::size_t pending_ = 0;  // begin_message: offset of its data in chunk_ (0: none pending)
  std::size_t pending_record_ = 0;  // ... and of its record (before the Schema/Channel records it added)
  bool failed_ = false;  // a write failed: the file ends at its last complete chunk, close() adds no summary
  std::uint16_t pending_channel_ = 0;
  std::uint64_t pending_time_ = 0, saved_start_ = 0, saved_end_ = 0;
  struct Schema {
    std::uint16_t id;
    std::string name, encoding, data;
  };
  struct Channel {
    std::uint16_t id, schema_id;
    std::string topic, encoding;
    std::map<std::string, std::string> metadata;
    bool written = false;  // its Schema and Channel records are in the file (or the open chunk)
    std::uint64_t count = 0;
  };
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
    std::uint64_t index_length, compressed, uncompressed;
  };
  /// A full chunk on its way to the file.
  struct Job {
    std::string records;
    std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> index;
    std::uint64_t start = 0, end = 0;
    std::uint32_t crc = 0;  // of `records`
  };
  void write_chunk(Job& job);
  void take_back_pending();  // the chunk as before the last begin_message
  void flusher_main();
  void write_all(const std::string& bytes);
  void write_all(std::initializer_list<std::string_view> pieces);
  std::string schema_record(const Schema& s) const;
  std::string channel_record(const Channel& c) const;

  int fd_ = -1;
  std::string path_;
  Compression compression_ = Compression::kZstd;
  std::size_t chunk_bytes_ = 1u << 20;
  std::uint64_t offset_ = 0;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<bool> schema_written_;
  // The open chunk.
  std::string chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  // The CRC-32 of chunk_'s first crc_upto_ bytes: computed as each message ends, while its bytes are
  // in the cache (and on the caller's thread, off the flusher's).
  std::uint32_t chunk_crc_ = 0;
  std::size_t crc_upto_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;  // channel: (log time, offset)
  std::vector<ChunkIndex> chunk_indexes_;
  std::string compressed_;
  std::uint64_t message_count_ = 0, chunk_count_ = 0;
  std::uint64_t start_time_ = 0, end_time_ = 0;
  // background: the flusher thread and the chunk it writes (offset_, chunk_indexes_, chunk_count_ and
  // compressed_ are the flusher's while it runs; the caller reads them once it has joined it, in close).
  std::thread flusher_;
  std::mutex flush_mutex_;
  std::condition_variable flush_cv_;
  std::optional<Job> job_;
  std::string spare_;  // a written chunk's buffer, reused for the next one
  bool flusher_stop_ = false;
  std::exception_ptr flush_error_;
};

/// A file that is not a readable MCAP file: the message names the offset (or the channel).
class McapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct McapSchemaInfo {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};
struct McapChannelInfo {
  std::uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
  // Found by the scan:
  std::uint64_t messages = 0, bytes = 0;  // bytes: message data
  std::uint64_t start_time = 0, end_time = 0;
};
struct McapMessageView {
  const McapChannelInfo* channel;
  std::uint32_t sequence;
  std::uint64_t log_time, publish_time;
  std::string_view data;
};

struct McapScan {
  std::string profile, library;
  std::map<std::uint16_t, McapSchemaInfo> schemas;
  std::map<std::uint16_t, McapChannelInfo> channels;
  std::uint64_t chunks = 0;              // complete chunks read
  std::uint64_t compressed_bytes = 0;    // of the chunks' records
  std::uint64_t uncompressed_bytes = 0;
  std::map<std::string, std::uint64_t> compressions;  // chunks by compression ("" = none)
  std::uint64_t file_bytes = 0;
  bool data_end = false;
  bool summary = false;       // a summary section and footer were found: the file was closed
  bool statistics = false;    // a Statistics record was found
  std::uint64_t statistics_messages = 0;
  std::string incomplete;     // when the file ends early: what was left at which offset
  std::uint64_t skipped_records = 0;  // unknown opcodes, skipped as the specification says
};

/// Reads `path` from the start. Each channel is passed to `on_channel` when first defined (throw
/// McapError to refuse it) and each message to `on_message` (return false to stop). A file cut short
/// (no footer) is not an error: McapScan::summary is false and McapScan::incomplete says where it
/// ends. Throws McapError for bad magic, corrupt records, bad CRCs and unsupported compressions.
McapScan scan_mcap(const std::string& path, const std::function<void(const McapChannelInfo&, const McapSchemaInfo*)>& on_channel,
                   const std::function<bool(const McapMessageView&)>& on_message);

}  // namespace sgflow::detail
