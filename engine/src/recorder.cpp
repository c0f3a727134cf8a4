#include "recorder.hpp"

#include "idl_schemas.hpp"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/Exception.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <set>
#include <stdexcept>

#include <dlfcn.h>

namespace sgflow::detail {

using eprosima::fastcdr::Cdr;
using eprosima::fastcdr::FastBuffer;

namespace {
constexpr std::size_t kEnvelopeBytes = 4 + 40;  // encapsulation, then the envelope (as dds_transport.cpp)
constexpr int kViewJpegQuality = 85;
// The writer thread is woken once this many messages wait in a worker's queue, or every kLinger.
constexpr std::size_t kWakeBatch = 256;
constexpr std::chrono::milliseconds kLinger{2};

bool drop_policy(const std::string& policy) {
  if (policy == "drop") return true;
  if (policy != "block") throw std::runtime_error("--record-policy must be block or drop, not '" + policy + "'");
  return false;
}

// foxglove::CompressedImage in OMG IDL, with the Time it uses: the field names, types and order of the
// public Foxglove schema (docs.foxglove.dev, "CompressedImage"; @foxglove/schemas), self-contained as
// an MCAP omgidl schema must be.
constexpr const char* kFoxgloveImageIdl = R"(module foxglove {
struct Time {
  uint32 sec;
  uint32 nsec;
};
// A compressed image
struct CompressedImage {
  Time timestamp;       // sgflow: the header stamp (steady clock)
  string frame_id;      // sgflow: the camera frame of the RgbdFrame (camera_in_base.child)
  sequence<uint8> data; // the JPEG bytes
  string format;        // "jpeg"
};
};
)";

std::filesystem::path viewer_library() {
  return std::filesystem::path(PluginRegistry::default_plugin_dir()).parent_path() / "viewers" / "libsgflow_foxglove.so";
}
}  // namespace

Recorder::Recorder(const GraphModel& model, const RunOptions& options, std::size_t producers)
    : path_(options.record_path),
      graph_name_(model.name),
      run_id_(options.run_id),
      queue_(producers, options.record_queue, drop_policy(options.record_policy), kWakeBatch, kLinger),
      log_(options.log),
      quiet_(options.quiet) {
  McapWriter::Compression compression = McapWriter::Compression::kZstd;
  if (options.record_compression == "none") compression = McapWriter::Compression::kNone;
  else if (options.record_compression == "lz4") compression = McapWriter::Compression::kLz4;
  else if (options.record_compression != "zstd") {
    throw std::runtime_error("--record-compression must be zstd, lz4 or none, not '" + options.record_compression + "'");
  }
  if (options.record_viewer == "foxglove") {
    const std::string lib = viewer_library().string();
    if (!std::filesystem::exists(lib)) {
      throw std::runtime_error("record viewer foxglove needs " + lib + ", which this build or install does not have");
    }
    dlerror();
    void* handle = dlopen(lib.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (handle == nullptr) {
      const char* why = dlerror();
      throw std::runtime_error(lib + ": cannot be loaded: " + (why ? why : "unknown error"));
    }
    using Types = const char* (*)();
    auto types = reinterpret_cast<Types>(dlsym(handle, "sgflow_foxglove_view_types"));
    view_ = std::make_unique<View>();
    view_->jpeg = reinterpret_cast<decltype(View::jpeg)>(dlsym(handle, "sgflow_foxglove_view_jpeg"));
    if (types == nullptr || view_->jpeg == nullptr) throw std::runtime_error(lib + ": exports no sgflow_foxglove_view_types / _jpeg");
    std::string list = types();
    for (std::size_t at = 0; at <= list.size();) {
      const std::size_t comma = std::min(list.find(',', at), list.size());
      if (comma > at) view_->types.push_back(list.substr(at, comma - at));
      at = comma + 1;
    }
  } else if (!options.record_viewer.empty()) {
    throw std::runtime_error("--record-viewer must be foxglove (or empty: none), not '" + options.record_viewer + "'");
  }

  port_channel_.resize(model.stages.size());
  for (std::size_t s = 0; s < model.stages.size(); ++s) port_channel_[s].assign(model.stages[s].contract.outputs.size(), -1);
  auto add = [&](std::size_t s, std::size_t p, bool named) {
    if (port_channel_[s][p] >= 0) return;
    const StageModel& st = model.stages[s];
    const PortSpec& spec = st.contract.outputs[p];
    const std::string topic = st.id + "." + spec.name;
    if (spec.info != nullptr && (spec.info->wire_write == nullptr || find_idl_schema(spec.info->name) == nullptr)) {
      if (named) throw std::runtime_error("--record-edges: " + topic + " carries " + std::string(spec.info->name) +
                                          ", which has no schema in schemas/idl: it cannot be recorded");
      return;  // every edge by default: the ones that can be
    }
    port_channel_[s][p] = static_cast<int>(channels_.size());
    channels_.push_back(Channel{topic, spec.info});
  };
  if (options.record_edges.empty()) {
    std::set<std::pair<std::size_t, std::size_t>> consumed;
    for (const auto& e : model.edges) consumed.emplace(e.from_stage, e.from_port);
    for (const auto& [s, p] : consumed) add(s, p, false);
  } else {
    for (const std::string& name : options.record_edges) {
      const auto dot = name.rfind('.');
      const std::size_t s = dot == std::string::npos ? std::string::npos : model.stage_index(name.substr(0, dot));
      if (s == std::string::npos) {
        throw std::runtime_error("--record-edges: '" + name + "' names no stage of the graph (expected stage.port)");
      }
      const auto& outs = model.stages[s].contract.outputs;
      std::size_t p = 0;
      while (p < outs.size() && outs[p].name != name.substr(dot + 1)) ++p;
      if (p == outs.size()) {
        std::string known;
        for (const auto& o : outs) known += (known.empty() ? "" : ", ") + o.name;
        throw std::runtime_error("--record-edges: stage '" + model.stages[s].id + "' has no output '" + name.substr(dot + 1) +
                                 "' (its outputs: " + (known.empty() ? "none" : known) + ")");
      }
      add(s, p, true);
    }
  }
  // Compressed chunks are compressed and written by the writer's own thread while this recorder's
  // thread fills the next one; uncompressed ones by this thread (handing them to another core cost
  // more than the write: 0.45x against 0.83x of plain write(2) on the 2-core machine, README).
  writer_.open(path_, "sgflow", "sgflow " SGFLOW_VERSION_STRING, compression, options.record_chunk_bytes,
               compression != McapWriter::Compression::kNone);
  for (auto& ch : channels_) {
    if (ch.type != nullptr) define(ch, ch.type);
  }
  thread_ = std::thread([this] { writer_main(); });
}

Recorder::~Recorder() {
  if (thread_.joinable()) close();
}

bool Recorder::define(Channel& ch, const TypeInfo* type) {
  const IdlSchema* schema = find_idl_schema(type->name);
  if (type->wire_write == nullptr || schema == nullptr || schema->hash != type->hash) {
    ch.unrecordable = true;
    if (!quiet_) {
      const std::string line = "[warn] recording: " + ch.topic + " carries " + std::string(type->name) +
                               (schema != nullptr && type->wire_write != nullptr ? ", whose definition differs from this build's schemas/idl"
                                                                                 : ", which has no schema in schemas/idl") +
                               ": not recorded";
      if (log_) log_(line);
      else std::fprintf(stderr, "%s\n", line.c_str());
    }
    return false;
  }
  ch.type = type;
  auto it = schema_ids_.find(std::string(type->name));
  if (it == schema_ids_.end()) {
    it = schema_ids_.emplace(std::string(type->name), writer_.add_schema(std::string(schema->schema_name), "omgidl", std::string(schema->text))).first;
  }
  ch.mcap_id = writer_.add_channel(it->second, ch.topic, "cdr",
                                   {{"sgflow.type", std::string(type->name)},
                                    {"sgflow.idl_hash", hex64(type->hash)},
                                    {"sgflow.graph", graph_name_},
                                    {"sgflow.run_id", run_id_}});
  if (view_ != nullptr && std::find(view_->types.begin(), view_->types.end(), std::string(type->name)) != view_->types.end()) {
    if (view_->schema_id == 0) view_->schema_id = writer_.add_schema(kFoxgloveImageSchema, "omgidl", kFoxgloveImageIdl);
    ch.view_id = writer_.add_channel(view_->schema_id, ch.topic + "/image", "cdr",
                                     {{"sgflow.view", kFoxgloveImageSchema}, {"sgflow.view_of", ch.topic}, {"sgflow.graph", graph_name_},
                                      {"sgflow.run_id", run_id_}});
  }
  return true;
}

// The foxglove::CompressedImage of a recorded image: the JPEG from the view library, serialized here.
void Recorder::write_view(Channel& ch, const Packet& packet, std::uint64_t log_time) {
  if (ch.view_failed) return;
  if (const char* why = view_->jpeg(packet, kViewJpegQuality, view_->jpeg_buffer, view_->frame_id); why != nullptr) {
    ch.view_failed = true;
    if (!quiet_) {
      const std::string line = "[warn] recording: " + ch.topic + "/image (foxglove view): " + why + "; its images are left out";
      if (log_) log_(line);
      else std::fprintf(stderr, "%s\n", line.c_str());
    }
    return;
  }
  const std::string format = "jpeg";
  buffer_.assign(4 + 8 + 4 + view_->frame_id.size() + 1 + 3 + 4 + view_->jpeg_buffer.size() + 3 + 4 + format.size() + 1, 0);
  FastBuffer fb(buffer_.data(), buffer_.size());
  Cdr cdr(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
  cdr.serialize_encapsulation();
  const std::uint64_t ns = log_time;
  cdr << static_cast<std::uint32_t>(ns / 1'000'000'000u) << static_cast<std::uint32_t>(ns % 1'000'000'000u) << view_->frame_id;
  cdr << static_cast<std::uint32_t>(view_->jpeg_buffer.size());
  cdr.serializeArray(view_->jpeg_buffer.data(), view_->jpeg_buffer.size());
  cdr << format;
  writer_.add_message(ch.view_id, static_cast<std::uint32_t>(packet.header.sequence), log_time, log_time, buffer_.data(),
                      cdr.getSerializedDataLength());
}

void Recorder::writer_main() {
  std::vector<Item> batch;
  // Each round takes what the workers' queues hold, in the order it was emitted.
  while (queue_.pop(batch)) {
    for (Item& item : batch) {
      try {
        write(item);
      } catch (const std::exception& e) {
        if (error_.empty()) error_ = std::string("recording to ") + path_ + ": " + e.what();
      }
    }
    batch.clear();
  }
}

void Recorder::write(Item& item) {
  if (!error_.empty()) return;  // the file is unusable after a write error
  Channel& ch = channels_[static_cast<std::size_t>(item.channel)];
  if (ch.unrecordable || item.packet.type == nullptr || item.packet.payload == nullptr) return;
  if (ch.mcap_id == 0 && !define(ch, item.packet.type)) return;
  const TypeInfo& type = *item.packet.type;
  if (type.name != ch.type->name) return;  // an "any" port that changes type: only its first type is recorded
  write_recorded(writer_, ch.mcap_id, item.packet, ch.edge_sequence++);
  ++written_;
  if (ch.view_id != 0) write_view(ch, item.packet, static_cast<std::uint64_t>(std::max<std::int64_t>(item.packet.header.stamp_ns, 0)));
}

std::string Recorder::close() {
  queue_.close();
  if (thread_.joinable()) thread_.join();
  try {
    writer_.close();
  } catch (const std::exception& e) {
    if (error_.empty()) error_ = std::string("recording to ") + path_ + ": " + e.what();
  }
  file_bytes_ = writer_.file_bytes();
  return error_;
}

namespace {
// Into `out`, `capacity` zeroed bytes (Fast CDR skips alignment padding without writing it: bytes left
// from an earlier message there would make recordings of one run differ).
std::size_t serialize_recorded_into(const Packet& packet, std::uint64_t edge_sequence, char* out, std::size_t capacity) {
  FastBuffer fb(out, capacity);
  Cdr cdr(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
  const Header& h = packet.header;
  cdr.serialize_encapsulation();
  cdr << edge_sequence << h.sequence << h.stamp_ns << h.episode << h.origin << std::uint32_t{0};
  packet.type->wire_write(packet.payload.get(), cdr);
  return cdr.getSerializedDataLength();
}
}  // namespace

std::size_t serialize_recorded(const Packet& packet, std::uint64_t edge_sequence, std::vector<char>& buffer) {
  buffer.assign(kEnvelopeBytes + packet.type->wire_size(packet.payload.get()), 0);
  return serialize_recorded_into(packet, edge_sequence, buffer.data(), buffer.size());
}

void write_recorded(McapWriter& writer, std::uint16_t channel_id, const Packet& packet, std::uint64_t edge_sequence) {
  const std::size_t capacity = kEnvelopeBytes + packet.type->wire_size(packet.payload.get());
  const auto stamp = static_cast<std::uint64_t>(std::max<std::int64_t>(packet.header.stamp_ns, 0));
  char* at = writer.begin_message(channel_id, static_cast<std::uint32_t>(packet.header.sequence), stamp, stamp, capacity);
  std::size_t size = 0;
  try {
    size = serialize_recorded_into(packet, edge_sequence, at, capacity);
  } catch (...) {
    writer.abort_message();  // the message is not in the file (not an empty or half-written record)
    throw;
  }
  writer.end_message(size);
}

void check_recorded_channel(const McapChannelInfo& ch, const McapSchemaInfo* schema) {
  const std::string what = "channel '" + ch.topic + "' (id " + std::to_string(ch.id) + ")";
  if (ch.message_encoding != "cdr") throw McapError(what + ": message encoding '" + ch.message_encoding + "', sgflow reads cdr");
  if (schema == nullptr) throw McapError(what + ": has no schema");
  if (schema->encoding != "omgidl") throw McapError(what + ": unknown schema encoding '" + schema->encoding + "' (sgflow reads omgidl)");
  const auto type = ch.metadata.find("sgflow.type");
  if (type == ch.metadata.end()) throw McapError(what + ": no sgflow.type in its metadata (not recorded by sgflow)");
  const IdlSchema* known = find_idl_schema(type->second);
  if (known == nullptr) throw McapError(what + ": type " + type->second + " is not defined in this build's schemas/idl");
  const auto hash = ch.metadata.find("sgflow.idl_hash");
  const std::string ours = hex64(known->hash);
  if (hash == ch.metadata.end() || hash->second != ours) {
    throw McapError(what + ": IDL hash " + (hash == ch.metadata.end() ? std::string("(none)") : hash->second) + " of " + type->second +
                    " differs from this build's " + ours + " (recorded with other schemas/idl)");
  }
}

RecordedMessage decode_recorded(const McapMessageView& m, const TypeInfo& type) {
  std::vector<char> bytes(m.data.begin(), m.data.end());
  FastBuffer fb(bytes.data(), bytes.size());
  Cdr cdr(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
  RecordedMessage r;
  Header& h = r.packet.header;
  std::uint32_t eos = 0;
  try {
    cdr.read_encapsulation();
    cdr >> r.edge_sequence >> h.sequence >> h.stamp_ns >> h.episode >> h.origin >> eos;
    if (type.wire_read == nullptr) throw std::runtime_error("the type has no wire format");
    r.packet.payload = type.wire_read(cdr);
    r.packet.type = &type;
  } catch (const std::exception& e) {
    throw McapError("channel '" + m.channel->topic + "': the message with log time " + std::to_string(m.log_time) +
                    " does not decode as " + std::string(type.name) + ": " + e.what());
  }
  if (eos != 0 || cdr.getSerializedDataLength() != bytes.size()) {
    throw McapError("channel '" + m.channel->topic + "': the message with log time " + std::to_string(m.log_time) + " has " +
                    std::to_string(bytes.size() - cdr.getSerializedDataLength()) + " bytes after its " + std::string(type.name));
  }
  return r;
}

bool is_view_channel(const McapChannelInfo& ch) { return ch.metadata.count("sgflow.view") > 0; }

CompressedImage decode_compressed_image(const McapMessageView& m) {
  std::vector<char> bytes(m.data.begin(), m.data.end());
  FastBuffer fb(bytes.data(), bytes.size());
  Cdr cdr(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
  CompressedImage image;
  try {
    cdr.read_encapsulation();
    std::uint32_t size = 0;
    cdr >> image.sec >> image.nsec >> image.frame_id >> size;
    if (size > bytes.size()) throw std::runtime_error("data claims " + std::to_string(size) + " bytes");
    image.data.resize(size);
    cdr.deserializeArray(image.data.data(), size);
    cdr >> image.format;
  } catch (const std::exception& e) {
    throw McapError("channel '" + m.channel->topic + "': the message with log time " + std::to_string(m.log_time) +
                    " does not decode as " + kFoxgloveImageSchema + ": " + e.what());
  }
  return image;
}

std::int64_t recorded_stamp(const McapMessageView& m) {
  if (m.data.size() < kEnvelopeBytes) {
    throw McapError("channel '" + m.channel->topic + "': the message with log time " + std::to_string(m.log_time) + " has " +
                    std::to_string(m.data.size()) + " bytes, fewer than the " + std::to_string(kEnvelopeBytes) +
                    " of the encapsulation and the sgflow envelope");
  }
  std::array<char, kEnvelopeBytes> bytes{};
  std::copy_n(m.data.data(), kEnvelopeBytes, bytes.data());
  FastBuffer fb(bytes.data(), bytes.size());
  Cdr cdr(fb, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
  std::uint64_t edge_sequence = 0, sequence = 0;
  std::int64_t stamp = 0;
  try {
    cdr.read_encapsulation();
    cdr >> edge_sequence >> sequence >> stamp;
  } catch (const std::exception& e) {
    throw McapError("channel '" + m.channel->topic + "': the message with log time " + std::to_string(m.log_time) +
                    " has no readable sgflow envelope: " + e.what());
  }
  return stamp;
}

}  // namespace sgflow::detail
