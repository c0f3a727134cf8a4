#include "mcap.hpp"

#include <isa-l/crc.h>
#include <lz4frame.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <new>
#include <sstream>

#include <fcntl.h>
#include <climits>
#include <sys/uio.h>
#include <unistd.h>

namespace sgflow::detail {

namespace {

enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// Little-endian encoding of the specification's field types.
void put8(std::string& out, std::uint8_t v) { out.push_back(static_cast<char>(v)); }
template <class T>
void put_le(std::string& out, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xFF));
}
void put16(std::string& out, std::uint16_t v) { put_le(out, v); }
void put32(std::string& out, std::uint32_t v) { put_le(out, v); }
void put64(std::string& out, std::uint64_t v) { put_le(out, v); }
void put_string(std::string& out, std::string_view s) {
  put32(out, static_cast<std::uint32_t>(s.size()));
  out.append(s);
}
void put_record(std::string& out, std::uint8_t op, std::string_view content) {
  put8(out, op);
  put64(out, content.size());
  out.append(content);
}

std::string_view compression_name(McapWriter::Compression c) {
  switch (c) {
    case McapWriter::Compression::kZstd: return "zstd";
    case McapWriter::Compression::kLz4: return "lz4";
    case McapWriter::Compression::kNone: break;
  }
  return "";
}

}  // namespace

std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc) {
  // Intel ISA-L's (libisal): the reflected IEEE CRC-32 of zlib and gzip, which MCAP specifies, with
  // carry-less multiplication; 2.2 ms per 64 MiB here against 11 ms for zlib's crc32.
  return crc32_gzip_refl(crc, static_cast<const unsigned char*>(data), size);
}

std::string hex64(std::uint64_t v) {
  char buffer[17];
  std::snprintf(buffer, sizeof buffer, "%016llx", static_cast<unsigned long long>(v));
  return buffer;
}

std::string fnv1a64_hex(std::string_view text) {
  std::uint64_t h = 0xCBF29CE484222325ull;
  for (const char c : text) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001B3ull;
  }
  return hex64(h);
}

// ---------------------------------------------------------------------------------------------------
// Writer

McapWriter::~McapWriter() {
  if (fd_ >= 0) {
    try {
      close();
    } catch (...) {
    }
  }
  if (flusher_.joinable()) {  // close() threw before it stopped the flusher
    {
      std::lock_guard lock(flush_mutex_);
      flusher_stop_ = true;
    }
    flush_cv_.notify_all();
    flusher_.join();
  }
}

void McapWriter::flusher_main() {
  for (;;) {
    std::unique_lock lock(flush_mutex_);
    flush_cv_.wait(lock, [&] { return job_.has_value() || flusher_stop_; });
    if (!job_) return;
    lock.unlock();
    try {
      if (!flush_error_) write_chunk(*job_);
    } catch (...) {
      flush_error_ = std::current_exception();
    }
    lock.lock();
    spare_.swap(job_->records);
    job_.reset();
    lock.unlock();
    flush_cv_.notify_all();
  }
}


void McapWriter::write_all(std::initializer_list<std::string_view> pieces) {
  std::vector<iovec> iov;
  std::uint64_t total = 0;
  for (const auto& p : pieces) {
    if (p.empty()) continue;
    iov.push_back(iovec{const_cast<char*>(p.data()), p.size()});
    total += p.size();
  }
  std::size_t first = 0;
  while (first < iov.size()) {
    const ssize_t n = ::writev(fd_, iov.data() + first, static_cast<int>(std::min<std::size_t>(iov.size() - first, IOV_MAX)));
    if (n < 0) {
      if (errno == EINTR) continue;
      failed_ = true;
      throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
    }
    auto left = static_cast<std::size_t>(n);
    while (first < iov.size() && left >= iov[first].iov_len) left -= iov[first++].iov_len;
    if (left > 0) {
      iov[first].iov_base = static_cast<char*>(iov[first].iov_base) + left;
      iov[first].iov_len -= left;
    }
  }
  offset_ += total;
}

void McapWriter::write_all(const std::string& bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      failed_ = true;
      throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(n);
  }
  offset_ += bytes.size();
}

void McapWriter::open(const std::string& path, std::string_view profile, std::string_view library, Compression compression,
                      std::size_t chunk_bytes, bool background) {
  path_ = path;
  compression_ = compression;
  chunk_bytes_ = chunk_bytes == 0 ? 1 : chunk_bytes;
  chunk_.reserve(std::min<std::size_t>(chunk_bytes_, std::size_t{64} << 20) + 4096);
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error("cannot create " + path + ": " + std::strerror(errno));
  std::string out(kMcapMagic, sizeof kMcapMagic);
  std::string header;
  put_string(header, profile);
  put_string(header, library);
  put_record(out, kHeader, header);
  write_all(out);
  if (background) {
    flusher_stop_ = false;
    flush_error_ = nullptr;
    flusher_ = std::thread([this] { flusher_main(); });
  }
}

std::uint16_t McapWriter::add_schema(std::string name, std::string encoding, std::string data) {
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);
  schemas_.push_back(Schema{id, std::move(name), std::move(encoding), std::move(data)});
  schema_written_.push_back(false);
  return id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema_id, std::string topic, std::string message_encoding,
                                      std::map<std::string, std::string> metadata) {
  const auto id = static_cast<std::uint16_t>(channels_.size() + 1);
  channels_.push_back(Channel{id, schema_id, std::move(topic), std::move(message_encoding), std::move(metadata)});
  return id;
}

std::string McapWriter::schema_record(const Schema& s) const {
  std::string c;
  put16(c, s.id);
  put_string(c, s.name);
  put_string(c, s.encoding);
  put_string(c, s.data);  // uint32 length-prefixed bytes
  std::string r;
  put_record(r, kSchema, c);
  return r;
}

std::string McapWriter::channel_record(const Channel& ch) const {
  std::string c;
  put16(c, ch.id);
  put16(c, ch.schema_id);
  put_string(c, ch.topic);
  put_string(c, ch.encoding);
  std::string map;
  for (const auto& [k, v] : ch.metadata) {
    put_string(map, k);
    put_string(map, v);
  }
  put_string(c, map);
  std::string r;
  put_record(r, kChannel, c);
  return r;
}

void McapWriter::add_message(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time, std::uint64_t publish_time,
                             const void* data, std::size_t size) {
  char* at = begin_message(channel_id, sequence, log_time, publish_time, size);
  if (size > 0) std::memcpy(at, data, size);
  end_message(size);
}

char* McapWriter::begin_message(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time, std::uint64_t publish_time,
                                std::size_t capacity) {
  if (pending_ != 0) throw std::logic_error("McapWriter: begin_message before the previous message's end_message");
  Channel& ch = channels_.at(channel_id - 1);
  if (!ch.written) {
    if (ch.schema_id != 0 && !schema_written_[ch.schema_id - 1]) {
      chunk_ += schema_record(schemas_[ch.schema_id - 1]);
      schema_written_[ch.schema_id - 1] = true;
    }
    chunk_ += channel_record(ch);
    ch.written = true;
  }
  saved_start_ = chunk_start_;
  saved_end_ = chunk_end_;
  const bool first_in_chunk = chunk_index_.empty();
  pending_record_ = chunk_.size();
  pending_channel_ = channel_id;
  pending_time_ = log_time;
  chunk_index_[channel_id].emplace_back(log_time, pending_record_);
  try {
    put8(chunk_, kMessage);
    put64(chunk_, 2 + 4 + 8 + 8 + capacity);  // set again by end_message
    put16(chunk_, channel_id);
    put32(chunk_, sequence);
    put64(chunk_, log_time);
    put64(chunk_, publish_time);
    chunk_.resize(chunk_.size() + capacity);  // zeroed: a serializer that skips padding leaves zeros there
  } catch (...) {  // no memory for it: the chunk stays as it was
    take_back_pending();
    throw;
  }
  if (first_in_chunk) chunk_start_ = chunk_end_ = log_time;
  chunk_start_ = std::min(chunk_start_, log_time);
  chunk_end_ = std::max(chunk_end_, log_time);
  pending_ = pending_record_ + 31;  // opcode, length, channel, sequence, log and publish time
  return chunk_.data() + pending_;
}

void McapWriter::abort_message() {
  if (pending_ != 0) take_back_pending();
}

void McapWriter::take_back_pending() {
  chunk_.resize(pending_record_);
  auto it = chunk_index_.find(pending_channel_);
  if (it != chunk_index_.end()) {
    it->second.pop_back();
    if (it->second.empty()) chunk_index_.erase(it);
  }
  chunk_start_ = saved_start_;
  chunk_end_ = saved_end_;
  pending_ = 0;
}

void McapWriter::end_message(std::size_t size) {
  if (pending_ == 0 || pending_ + size > chunk_.size()) throw std::logic_error("McapWriter: end_message without begin_message, or past its capacity");
  chunk_.resize(pending_ + size);
  const std::uint64_t length = 2 + 4 + 8 + 8 + size;
  for (int b = 0; b < 8; ++b) chunk_[pending_ - 30 + static_cast<std::size_t>(b)] = static_cast<char>((length >> (8 * b)) & 0xFF);
  const std::uint64_t log_time = pending_time_;
  if (message_count_ == 0) start_time_ = end_time_ = log_time;
  start_time_ = std::min(start_time_, log_time);
  end_time_ = std::max(end_time_, log_time);
  ++message_count_;
  ++channels_.at(pending_channel_ - 1).count;
  pending_ = 0;
  chunk_crc_ = crc32(chunk_.data() + crc_upto_, chunk_.size() - crc_upto_, chunk_crc_);
  crc_upto_ = chunk_.size();
  if (chunk_.size() >= chunk_bytes_) flush_chunk();
}

void McapWriter::flush_chunk() {
  if (chunk_.empty()) return;
  Job job;
  job.crc = crc32(chunk_.data() + crc_upto_, chunk_.size() - crc_upto_, chunk_crc_);
  chunk_crc_ = 0;
  crc_upto_ = 0;
  job.records.swap(chunk_);
  job.index.swap(chunk_index_);
  job.start = chunk_start_;
  job.end = chunk_end_;
  chunk_index_.clear();
  if (!flusher_.joinable()) {
    write_chunk(job);
    chunk_.swap(job.records);  // keeps its capacity
    chunk_.clear();
    return;
  }
  {
    std::unique_lock lock(flush_mutex_);
    flush_cv_.wait(lock, [&] { return !job_.has_value(); });
    if (flush_error_) std::rethrow_exception(flush_error_);
    job_ = std::move(job);
    chunk_.swap(spare_);
  }
  flush_cv_.notify_all();
  chunk_.clear();
  if (chunk_.capacity() < std::min<std::size_t>(chunk_bytes_, std::size_t{64} << 20)) {
    chunk_.reserve(std::min<std::size_t>(chunk_bytes_, std::size_t{64} << 20) + 4096);
  }
}

void McapWriter::write_chunk(Job& job) {
  const std::string& chunk = job.records;
  std::string_view records = chunk;
  if (compression_ == Compression::kZstd) {
    compressed_.resize(ZSTD_compressBound(chunk.size()));
    const std::size_t n = ZSTD_compress(compressed_.data(), compressed_.size(), chunk.data(), chunk.size(), 1);
    if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
    compressed_.resize(n);
    records = compressed_;
  } else if (compression_ == Compression::kLz4) {
    // The LZ4 frame format (what MCAP's "lz4" is), declaring its content size.
    LZ4F_preferences_t prefs{};
    prefs.frameInfo.contentSize = chunk.size();
    compressed_.resize(LZ4F_compressFrameBound(chunk.size(), &prefs));
    const std::size_t n = LZ4F_compressFrame(compressed_.data(), compressed_.size(), chunk.data(), chunk.size(), &prefs);
    if (LZ4F_isError(n)) throw std::runtime_error(std::string("lz4: ") + LZ4F_getErrorName(n));
    compressed_.resize(n);
    records = compressed_;
  }
  const bool any_message = !job.index.empty();
  const std::uint64_t chunk_start = job.start, chunk_end = job.end;
  std::string head;
  put8(head, kChunk);
  const std::uint64_t content = 8 + 8 + 8 + 4 + 4 + compression_name(compression_).size() + 8 + records.size();
  put64(head, content);
  put64(head, any_message ? chunk_start : 0);
  put64(head, any_message ? chunk_end : 0);
  put64(head, chunk.size());
  put32(head, job.crc);
  put_string(head, compression_name(compression_));
  put64(head, records.size());
  const std::uint64_t chunk_length = head.size() + records.size();
  ChunkIndex index{any_message ? chunk_start : 0, any_message ? chunk_end : 0, offset_, chunk_length, {}, 0, records.size(),
                   chunk.size()};
  // The message indexes follow the chunk, one per channel that has messages in it.
  std::string tail;
  for (const auto& [channel, entries] : job.index) {
    index.index_offsets[channel] = offset_ + chunk_length + tail.size();
    std::string c;
    put16(c, channel);
    put32(c, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [time, at] : entries) {
      put64(c, time);
      put64(c, at);
    }
    put_record(tail, kMessageIndex, c);
  }
  index.index_length = tail.size();
  // One writev(2) per chunk (no copy of the records): a killed writer leaves whole chunks and at most
  // one partial one at the end.
  write_all({std::string_view(head), records, std::string_view(tail)});
  chunk_indexes_.push_back(std::move(index));
  ++chunk_count_;
}

void McapWriter::close() {
  if (fd_ < 0) return;
  abort_message();  // a message begun and never ended is not in the file
  if (!failed_) {
    try {
      flush_chunk();
    } catch (...) {
      failed_ = true;
    }
  }
  if (flusher_.joinable()) {
    {
      std::unique_lock lock(flush_mutex_);
      flush_cv_.wait(lock, [&] { return !job_.has_value(); });
      flusher_stop_ = true;
    }
    flush_cv_.notify_all();
    flusher_.join();
    if (flush_error_) {
      const std::exception_ptr error = flush_error_;
      flush_error_ = nullptr;
      ::close(fd_);
      fd_ = -1;
      std::rethrow_exception(error);
    }
  }
  if (failed_) {  // after a failed write the offsets are unknown: no summary, the file ends at its last complete chunk
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error("cannot finish " + path_ + ": a write failed; the file ends at its last complete chunk, without a summary");
  }
  std::string out;
  std::string data_end;
  put32(data_end, 0);  // data_section_crc: not computed
  put_record(out, kDataEnd, data_end);
  const std::uint64_t summary_start = offset_ + out.size();
  // Summary, grouped by opcode; each group's position for the summary offsets.
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> groups;
  auto group = [&](std::uint8_t op, const std::function<void(std::string&)>& fill) {
    std::string g;
    fill(g);
    if (g.empty()) return;
    groups.emplace_back(op, offset_ + out.size(), g.size());
    out += g;
  };
  group(kSchema, [&](std::string& g) {
    for (const auto& s : schemas_) g += schema_record(s);
  });
  group(kChannel, [&](std::string& g) {
    for (const auto& c : channels_) g += channel_record(c);
  });
  group(kStatistics, [&](std::string& g) {
    std::string c;
    put64(c, message_count_);
    put16(c, static_cast<std::uint16_t>(schemas_.size()));
    put32(c, static_cast<std::uint32_t>(channels_.size()));
    put32(c, 0);  // attachments
    put32(c, 0);  // metadata
    put32(c, static_cast<std::uint32_t>(chunk_count_));
    put64(c, start_time_);
    put64(c, end_time_);
    std::string map;
    for (const auto& ch : channels_) {
      put16(map, ch.id);
      put64(map, ch.count);
    }
    put_string(c, map);
    put_record(g, kStatistics, c);
  });
  group(kChunkIndex, [&](std::string& g) {
    for (const auto& ci : chunk_indexes_) {
      std::string c;
      put64(c, ci.start_time);
      put64(c, ci.end_time);
      put64(c, ci.offset);
      put64(c, ci.length);
      std::string map;
      for (const auto& [ch, at] : ci.index_offsets) {
        put16(map, ch);
        put64(map, at);
      }
      put_string(c, map);
      put64(c, ci.index_length);
      put_string(c, compression_name(compression_));
      put64(c, ci.compressed);
      put64(c, ci.uncompressed);
      put_record(g, kChunkIndex, c);
    }
  });
  const std::uint64_t summary_offset_start = offset_ + out.size();
  for (const auto& [op, start, length] : groups) {
    std::string c;
    put8(c, op);
    put64(c, start);
    put64(c, length);
    put_record(out, kSummaryOffset, c);
  }
  std::string footer;
  put8(footer, kFooter);
  put64(footer, 8 + 8 + 4);
  put64(footer, summary_start);
  put64(footer, groups.empty() ? 0 : summary_offset_start);
  out += footer;
  const std::size_t summary_at = static_cast<std::size_t>(summary_start - offset_);
  put32(out, crc32(out.data() + summary_at, out.size() - summary_at));
  out.append(kMcapMagic, sizeof kMcapMagic);
  write_all(out);
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) throw std::runtime_error("cannot close " + path_ + ": " + std::strerror(errno));
}

// ---------------------------------------------------------------------------------------------------
// Reader

namespace {

struct Cursor {
  std::string_view data;
  std::size_t pos = 0;
  std::uint64_t base = 0;  // file offset of data[0], for messages (0 inside a chunk's records: see where)
  std::string where;       // what is being read, for messages
  [[noreturn]] void fail(const std::string& what) const {
    throw McapError(where + ": " + what + " (at byte " + std::to_string(base + pos) + ")");
  }
  void need(std::size_t n) const {
    if (data.size() - pos < n) fail("record ends early");
  }
  template <class T>
  T le() {
    need(sizeof(T));
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(data[pos + i])) << (8 * i);
    pos += sizeof(T);
    return static_cast<T>(v);
  }
  std::string_view bytes(std::size_t n) {
    need(n);
    auto v = data.substr(pos, n);
    pos += n;
    return v;
  }
  std::string string() { return std::string(bytes(le<std::uint32_t>())); }
};

McapSchemaInfo parse_schema(Cursor c) {
  McapSchemaInfo s;
  s.id = c.le<std::uint16_t>();
  s.name = c.string();
  s.encoding = c.string();
  s.data = c.string();
  return s;
}

McapChannelInfo parse_channel(Cursor c) {
  McapChannelInfo ch;
  ch.id = c.le<std::uint16_t>();
  ch.schema_id = c.le<std::uint16_t>();
  ch.topic = c.string();
  ch.message_encoding = c.string();
  const auto map_len = c.le<std::uint32_t>();
  Cursor m{c.bytes(map_len), 0, c.base + c.pos - map_len, c.where};
  while (m.pos < m.data.size()) {
    std::string k = m.string();
    ch.metadata[k] = m.string();
  }
  return ch;
}

struct Scanner {
  McapScan scan;
  const std::function<void(const McapChannelInfo&, const McapSchemaInfo*)>& on_channel;
  const std::function<bool(const McapMessageView&)>& on_message;
  bool stopped = false;

  void add_schema(const Cursor& c) {
    McapSchemaInfo s = parse_schema(c);
    if (s.id == 0) return;  // invalid, ignored as the specification says
    scan.schemas.try_emplace(s.id, std::move(s));
  }
  void add_channel(const Cursor& c) {
    McapChannelInfo ch = parse_channel(c);
    if (scan.channels.count(ch.id) != 0) return;  // a repeat (summary)
    if (ch.schema_id != 0 && scan.schemas.count(ch.schema_id) == 0) {
      c.fail("channel '" + ch.topic + "' refers to schema " + std::to_string(ch.schema_id) + ", which is not defined before it");
    }
    const McapSchemaInfo* schema = ch.schema_id == 0 ? nullptr : &scan.schemas.at(ch.schema_id);
    on_channel(ch, schema);
    scan.channels.emplace(ch.id, std::move(ch));
  }
  void message(Cursor c) {
    const auto channel_id = c.le<std::uint16_t>();
    const auto sequence = c.le<std::uint32_t>();
    const auto log_time = c.le<std::uint64_t>();
    const auto publish_time = c.le<std::uint64_t>();
    const auto it = scan.channels.find(channel_id);
    if (it == scan.channels.end()) c.fail("a message on channel " + std::to_string(channel_id) + ", which is not defined before it");
    McapChannelInfo& ch = it->second;
    const std::string_view data = c.data.substr(c.pos);
    if (ch.messages == 0) ch.start_time = ch.end_time = log_time;
    ch.start_time = std::min(ch.start_time, log_time);
    ch.end_time = std::max(ch.end_time, log_time);
    ++ch.messages;
    ch.bytes += data.size();
    if (!stopped && !on_message(McapMessageView{&ch, sequence, log_time, publish_time, data})) stopped = true;
  }

  // The records of `c` from c.pos to its end; `in_chunk` allows only what a chunk may hold.
  void records(Cursor& c, bool top_level) {
    while (c.pos < c.data.size() && !stopped) {
      const std::size_t at = c.pos;
      if (c.data.size() - c.pos < 9) {
        if (top_level) {
          scan.incomplete = "a record header cut short at byte " + std::to_string(c.base + at);
          return;
        }
        c.fail("a record header ends early");
      }
      const auto op = c.le<std::uint8_t>();
      const auto length = c.le<std::uint64_t>();
      if (length > c.data.size() - c.pos) {
        if (top_level) {
          scan.incomplete = "a record (opcode 0x" + hex2(op) + ") of " + std::to_string(length) + " bytes cut short at byte " +
                            std::to_string(c.base + at);
          return;
        }
        c.pos = at;
        c.fail("a record (opcode 0x" + hex2(op) + ") of " + std::to_string(length) + " bytes runs past the end of its chunk");
      }
      Cursor r{c.data.substr(c.pos, length), 0, c.base + c.pos, c.where};
      c.pos += length;
      if (op == 0) {
        Cursor here{c.data, at, c.base, c.where};
        here.fail("invalid opcode 0x00");
      }
      if (!top_level && op != kSchema && op != kChannel && op != kMessage) {
        ++scan.skipped_records;
        continue;
      }
      switch (op) {
        case kHeader:
          scan.profile = r.string();
          scan.library = r.string();
          break;
        case kSchema: add_schema(r); break;
        case kChannel: add_channel(r); break;
        case kMessage: message(r); break;
        case kChunk: chunk(r, c.base + at); break;
        case kDataEnd: scan.data_end = true; break;
        case kStatistics:
          scan.statistics = true;
          scan.statistics_messages = r.le<std::uint64_t>();
          break;
        case kFooter:
          if (c.data.size() - c.pos != sizeof kMcapMagic || c.data.substr(c.pos) != std::string_view(kMcapMagic, sizeof kMcapMagic)) {
            Cursor end{c.data, c.pos, c.base, c.where};
            end.fail("the footer is not followed by the closing magic");
          }
          scan.summary = true;
          c.pos = c.data.size();
          return;
        case kMessageIndex:
        case kChunkIndex:
        case kSummaryOffset:
        case 0x09:  // attachment
        case 0x0A:  // attachment index
        case 0x0C:  // metadata
        case 0x0D:  // metadata index
          break;
        default: ++scan.skipped_records; break;  // unknown opcodes are skipped (specification)
      }
    }
  }

  static std::string hex2(std::uint8_t v) {
    char b[3];
    std::snprintf(b, sizeof b, "%02x", v);
    return b;
  }

  // Decompresses every zstd frame of `records` into `out` as output arrives (in steps of at most 1 MiB),
  // failing once it passes `limit` bytes; returns the bytes produced.
  static std::size_t zstd_decompress_bounded(std::string_view records, std::uint64_t limit, std::string& out, const std::string& where) {
    std::unique_ptr<ZSTD_DCtx, std::size_t (*)(ZSTD_DCtx*)> ctx(ZSTD_createDCtx(), &ZSTD_freeDCtx);
    if (!ctx) throw McapError(where + ": no memory for a zstd context");
    constexpr std::size_t kStep = std::size_t{1} << 20;
    ZSTD_inBuffer in{records.data(), records.size(), 0};
    std::size_t produced = 0;
    std::size_t pending = 1;  // ZSTD_decompressStream's hint: 0 once a frame is complete
    try {
      while (in.pos < in.size || pending != 0) {
        if (produced == out.size()) {
          if (produced > limit) break;
          out.resize(produced + static_cast<std::size_t>(std::min<std::uint64_t>(kStep, limit - produced + 1)));
        }
        ZSTD_outBuffer o{out.data(), out.size(), produced};
        const std::size_t before_in = in.pos;
        pending = ZSTD_decompressStream(ctx.get(), &o, &in);
        if (ZSTD_isError(pending)) throw McapError(where + ": zstd cannot decompress its records: " + ZSTD_getErrorName(pending));
        const bool progress = o.pos != produced || in.pos != before_in;
        produced = o.pos;
        if (!progress && o.pos < o.size) throw McapError(where + ": zstd cannot decompress its records: the frame ends early");
      }
    } catch (const std::bad_alloc&) {
      throw McapError(where + ": no memory for its records after " + std::to_string(produced) + " decompressed bytes");
    }
    if (produced > limit) throw McapError(where + ": its records decompress to more than its uncompressed_size of " + std::to_string(limit) + " bytes");
    out.resize(produced);
    return produced;
  }

  // The same for the LZ4 frames of `records` (one or more, one after the other).
  static std::size_t lz4_decompress_bounded(std::string_view records, std::uint64_t limit, std::string& out, const std::string& where) {
    LZ4F_dctx* raw = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&raw, LZ4F_VERSION))) throw McapError(where + ": no memory for an lz4 context");
    std::unique_ptr<LZ4F_dctx, LZ4F_errorCode_t (*)(LZ4F_dctx*)> ctx(raw, &LZ4F_freeDecompressionContext);
    constexpr std::size_t kStep = std::size_t{1} << 20;
    std::size_t consumed = 0, produced = 0;
    std::size_t pending = 1;  // LZ4F_decompress's hint: 0 once a frame is complete
    try {
      while (consumed < records.size() || pending != 0) {
        if (produced == out.size()) {
          if (produced > limit) break;
          out.resize(produced + static_cast<std::size_t>(std::min<std::uint64_t>(kStep, limit - produced + 1)));
        }
        std::size_t room = out.size() - produced, available = records.size() - consumed;
        pending = LZ4F_decompress(ctx.get(), out.data() + produced, &room, records.data() + consumed, &available, nullptr);
        if (LZ4F_isError(pending)) throw McapError(where + ": lz4 cannot decompress its records: " + LZ4F_getErrorName(pending));
        consumed += available;
        produced += room;
        if (room == 0 && available == 0) throw McapError(where + ": lz4 cannot decompress its records: the frame ends early");
      }
    } catch (const std::bad_alloc&) {
      throw McapError(where + ": no memory for its records after " + std::to_string(produced) + " decompressed bytes");
    }
    if (produced > limit) throw McapError(where + ": its records decompress to more than its uncompressed_size of " + std::to_string(limit) + " bytes");
    out.resize(produced);
    return produced;
  }

  void chunk(Cursor r, std::uint64_t offset) {
    const std::string where = r.where + ": the chunk at byte " + std::to_string(offset);
    r.where = where;
    r.le<std::uint64_t>();  // message_start_time
    r.le<std::uint64_t>();  // message_end_time
    const auto uncompressed_size = r.le<std::uint64_t>();
    const auto crc = r.le<std::uint32_t>();
    const std::string compression = r.string();
    const auto size = r.le<std::uint64_t>();
    const std::string_view records = r.bytes(size);
    std::string buffer;
    std::string_view plain;
    if (compression.empty()) {
      if (uncompressed_size != size) r.fail("uncompressed_size " + std::to_string(uncompressed_size) + " differs from the records' " + std::to_string(size) + " bytes");
      plain = records;
    } else if (compression == "zstd") {
      if (uncompressed_size > (std::uint64_t{1} << 34)) r.fail("an implausible uncompressed_size " + std::to_string(uncompressed_size));
      // Nothing is allocated on the chunk's word alone: a frame that declares its content size must
      // declare this one, and one that does not is held to 1 GiB.
      const unsigned long long declared = ZSTD_getFrameContentSize(records.data(), records.size());
      if (declared == ZSTD_CONTENTSIZE_ERROR) r.fail("its records are not a zstd frame");
      if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared != uncompressed_size) {
        r.fail("uncompressed_size " + std::to_string(uncompressed_size) + " differs from the " + std::to_string(declared) + " bytes its zstd frame declares");
      }
      if (declared == ZSTD_CONTENTSIZE_UNKNOWN && uncompressed_size > (std::uint64_t{1} << 30)) {
        r.fail("uncompressed_size " + std::to_string(uncompressed_size) + " for a zstd frame that does not declare its size (at most 1 GiB is read that way)");
      }
      // The buffer grows with what the frames really produce, never with what the chunk or the frame
      // header claims: a 94-byte file claiming 15 GiB allocated all of it before decompressing (fuzz_mcap).
      const std::size_t n = zstd_decompress_bounded(records, uncompressed_size, buffer, where);
      if (n != uncompressed_size) throw McapError(where + ": its records decompress to " + std::to_string(n) + " bytes, not " + std::to_string(uncompressed_size));
      plain = buffer;
    } else if (compression == "lz4") {
      if (uncompressed_size > (std::uint64_t{1} << 34)) r.fail("an implausible uncompressed_size " + std::to_string(uncompressed_size));
      // As for zstd, the buffer grows with what the frames produce, not with the size they claim.
      const std::size_t n = lz4_decompress_bounded(records, uncompressed_size, buffer, where);
      if (n != uncompressed_size) throw McapError(where + ": its records decompress to " + std::to_string(n) + " bytes, not " + std::to_string(uncompressed_size));
      plain = buffer;
    } else {
      throw McapError(where + ": unsupported compression '" + compression + "' (this reader has zstd, lz4 and none)");
    }
    if (crc != 0) {
      const std::uint32_t actual = crc32(plain.data(), plain.size());
      if (actual != crc) {
        char b[96];
        std::snprintf(b, sizeof b, "CRC-32 of its records is %08x, the chunk says %08x", actual, crc);
        throw McapError(where + ": " + b + " (corrupt)");
      }
    }
    Cursor inner{plain, 0, 0, where + ", records"};
    // Offsets inside a chunk are relative to its uncompressed records.
    records_in_chunk(inner);
    ++scan.chunks;
    scan.compressed_bytes += size;
    scan.uncompressed_bytes += plain.size();
    ++scan.compressions[compression];
  }
  void records_in_chunk(Cursor& c) { records(c, false); }
};

}  // namespace

McapScan scan_mcap(const std::string& path, const std::function<void(const McapChannelInfo&, const McapSchemaInfo*)>& on_channel,
                   const std::function<bool(const McapMessageView&)>& on_message) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw McapError(path + ": cannot open: " + std::strerror(errno));
  std::stringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  Scanner scanner{{}, on_channel, on_message};
  scanner.scan.file_bytes = text.size();
  if (text.size() < sizeof kMcapMagic || std::string_view(text).substr(0, sizeof kMcapMagic) != std::string_view(kMcapMagic, sizeof kMcapMagic)) {
    throw McapError(path + ": not an MCAP file (no MCAP magic at byte 0)");
  }
  Cursor c{text, sizeof kMcapMagic, 0, path};
  scanner.records(c, true);
  if (!scanner.scan.summary && scanner.scan.incomplete.empty() && !scanner.stopped) {
    scanner.scan.incomplete = "the file ends at byte " + std::to_string(text.size()) + " without a footer";
  }
  return scanner.scan;
}

}  // namespace sgflow::detail
