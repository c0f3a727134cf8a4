#include "dds_transport.hpp"
#include "dds_qos.hpp"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastcdr/exceptions/BadParamException.h>
#include <fastcdr/exceptions/Exception.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <map>
#include <mutex>
#include <set>
#include <optional>
#include <sstream>
#include <thread>

#include <unistd.h>

namespace sgflow::detail {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;
using eprosima::fastcdr::Cdr;
using eprosima::fastcdr::FastBuffer;
using Clock = std::chrono::steady_clock;

namespace {

// A payload of the pool that only the pool owns is decoded into again; else a new one, kept when the
// pool has room. use_count() == 1 means no packet shares it and none can start to (copies are made
// from an owner); the fence orders this thread's writes after the last owner's reads, which happened
// before its release of the count.
// ThreadSanitizer does not model std::atomic_thread_fence (GCC refuses it under -fsanitize=thread), so a
// TSan build decodes every message into a new payload, as before the pool.
#if defined(__SANITIZE_THREAD__)
#define SGFLOW_NO_PAYLOAD_REUSE 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define SGFLOW_NO_PAYLOAD_REUSE 1
#endif
#endif
std::shared_ptr<const void> decode_reusing(const TypeInfo& type, Cdr& cdr, DdsPayloadPool& pool) {
#ifdef SGFLOW_NO_PAYLOAD_REUSE
  (void)pool;
  return type.wire_read(cdr);
#else
  for (const auto& p : pool.kept) {
    if (p.use_count() != 1) continue;
    std::atomic_thread_fence(std::memory_order_acquire);
    // The pool's payloads were made (not const) by wire_read: writing them is writing a T.
    type.wire_read_into(const_cast<void*>(p.get()), cdr);
    return p;
  }
  std::shared_ptr<const void> fresh = type.wire_read(cdr);
  ++pool.fresh;
  if (pool.kept.size() < DdsPayloadPool::kKept) pool.kept.push_back(fresh);
  return fresh;
#endif
}

}  // namespace

void decode_dds_sample(const TypeInfo& type, char* data, std::size_t size, DdsSample& out) {
  FastBuffer buffer(data, size);
  Cdr cdr(buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
  cdr.read_encapsulation();
  std::uint32_t eos = 0;
  Header& h = out.packet.header;
  cdr >> out.edge_sequence >> h.sequence >> h.stamp_ns >> h.episode >> h.origin >> eos;
  if (eos > 1) throw eprosima::fastcdr::exception::BadParamException("bad end-of-stream flag");
  out.end_of_stream = eos == 1;
  out.packet.type = &type;
  if (!out.end_of_stream && type.wire_read == nullptr) throw std::runtime_error("the type has no wire format");
  out.packet.payload = nullptr;
  if (!out.end_of_stream) out.packet.payload = out.pool != nullptr && type.wire_read_into != nullptr ? decode_reusing(type, cdr, *out.pool) : type.wire_read(cdr);
  if (!out.end_of_stream && cdr.getSerializedDataLength() != size) {
    throw eprosima::fastcdr::exception::BadParamException("trailing bytes after the message");
  }
}

namespace {

std::string hex64(std::uint64_t v) {
  char buffer[17];
  std::snprintf(buffer, sizeof buffer, "%016llx", static_cast<unsigned long long>(v));
  return buffer;
}

// An endpoint's instance handle (its GUID) in hex: acknowledgements name the writer they answer.
std::string handle_text(const dds::InstanceHandle_t& handle) {
  std::string text;
  char buffer[3];
  for (int i = 0; i < 16; ++i) {
    std::snprintf(buffer, sizeof buffer, "%02x", static_cast<unsigned>(handle.value[i]));
    text += buffer;
  }
  return text;
}

// ---------------------------------------------------------------------------------------------------
// The sample and its type support

using Sample = DdsSample;

constexpr std::uint32_t kEnvelopeBytes = 40;  // keeps the message 8-byte aligned after it

class PacketType : public dds::TopicDataType {
 public:
  PacketType(const TypeInfo* type, std::string dds_name) : type_(type) {
    setName(dds_name.c_str());
    m_typeSize = 4 + kEnvelopeBytes + 1024;  // a first guess: payloads grow on demand (dynamic memory policy)
    m_isGetKeyDefined = false;
    auto_fill_type_object(false);
    auto_fill_type_information(false);
  }

  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    const auto* s = static_cast<const Sample*>(data);
    FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->max_size);
    Cdr cdr(buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    payload->encapsulation = cdr.endianness() == Cdr::BIG_ENDIANNESS ? CDR_BE : CDR_LE;
    try {
      cdr.serialize_encapsulation();
      const Header& h = s->packet.header;
      cdr << s->edge_sequence << h.sequence << h.stamp_ns << h.episode << h.origin
          << static_cast<std::uint32_t>(s->end_of_stream ? 1 : 0);
      if (!s->end_of_stream) type_->wire_write(s->packet.payload.get(), cdr);
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;
    }
    payload->length = static_cast<std::uint32_t>(cdr.getSerializedDataLength());
    return true;
  }

  bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
    try {
      decode_dds_sample(*type_, reinterpret_cast<char*>(payload->data), payload->length, *static_cast<Sample*>(data));
    } catch (const std::exception& e) {
      // Fast DDS drops a sample whose deserialize fails; remember it so the reader reports it.
      std::lock_guard lock(mutex_);
      ++corrupt_;
      last_corrupt_ = std::to_string(payload->length) + " bytes: " + e.what();
      return false;
    }
    return true;
  }

  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    const auto* s = static_cast<const Sample*>(data);
    return [this, s]() -> std::uint32_t {
      const std::size_t message = s->end_of_stream ? 0 : type_->wire_size(s->packet.payload.get());
      return static_cast<std::uint32_t>(4 + kEnvelopeBytes + message);
    };
  }

  void* createData() override { return new Sample(); }
  void deleteData(void* data) override { delete static_cast<Sample*>(data); }
  bool getKey(void*, rtps::InstanceHandle_t*, bool) override { return false; }

  std::uint64_t corrupt(std::string* last) const {
    std::lock_guard lock(mutex_);
    if (last) *last = last_corrupt_;
    return corrupt_;
  }

 private:
  const TypeInfo* type_;
  mutable std::mutex mutex_;
  std::uint64_t corrupt_ = 0;
  std::string last_corrupt_;
};

// The control topic of a run with best-effort edges: short reliable text messages between partitions,
// "ready <partition>" once a partition's endpoints have all matched and "eos <topic> <last sequence>"
// when a best-effort edge ends (its own end-of-stream sample may be lost like any other).
struct ControlMessage {
  std::string text;
};

class ControlType : public dds::TopicDataType {
 public:
  ControlType() {
    setName("sgflow:control");
    m_typeSize = 4 + 4 + 1024;
    m_isGetKeyDefined = false;
    auto_fill_type_object(false);
    auto_fill_type_information(false);
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->max_size);
    Cdr cdr(buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    payload->encapsulation = cdr.endianness() == Cdr::BIG_ENDIANNESS ? CDR_BE : CDR_LE;
    try {
      cdr.serialize_encapsulation();
      cdr << static_cast<const ControlMessage*>(data)->text;
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;
    }
    payload->length = static_cast<std::uint32_t>(cdr.getSerializedDataLength());
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
    FastBuffer buffer(reinterpret_cast<char*>(payload->data), payload->length);
    Cdr cdr(buffer, Cdr::DEFAULT_ENDIAN, Cdr::DDS_CDR);
    try {
      cdr.read_encapsulation();
      cdr >> static_cast<ControlMessage*>(data)->text;
    } catch (const std::exception&) {
      return false;
    }
    return true;
  }
  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    const auto n = static_cast<const ControlMessage*>(data)->text.size();
    return [n] { return static_cast<std::uint32_t>(4 + 4 + n + 1); };
  }
  void* createData() override { return new ControlMessage(); }
  void deleteData(void* data) override { delete static_cast<ControlMessage*>(data); }
  bool getKey(void*, rtps::InstanceHandle_t*, bool) override { return false; }
};

}  // namespace

// ---------------------------------------------------------------------------------------------------
// The session: one participant per partition process, one writer or reader per crossing edge

struct CrossingEdge {
  std::string label;           // producer.port -> consumer.input
  std::string topic;
  std::string peer_partition;  // the other end
  bool outgoing = false;       // this partition writes it
  const EdgeModel* edge = nullptr;
  const TypeInfo* type = nullptr;
  std::string dds_type;  // type name on the wire: sgflow:<name>#<hash>
  PacketType* type_support = nullptr;
  dds::Topic* topic_entity = nullptr;
  dds::DataWriter* writer = nullptr;
  dds::DataReader* reader = nullptr;

  std::unique_ptr<dds::DataWriterListener> writer_listener;
  std::unique_ptr<dds::DataReaderListener> reader_listener;

  std::mutex mutex;
  int matched = 0;
  bool ever_matched = false;
  bool peer_lost = false;
  Clock::time_point lost_since;  // when peer_lost was set
  bool end_of_stream = false;  // reader: received; writer: sent
  std::optional<std::uint64_t> control_eos;  // best-effort reader: the writer's last sequence, from the control topic
  std::function<void()> waker;

  // A block edge with on_peer_lost: wait keeps what its reader has not taken. The reader reports on the
  // edge's acknowledgement topic (<topic>/_ack, RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1) how far it has
  // taken the stream of which writer; the writer never writes a message that would push one the reader
  // has not taken out of its history. Fast DDS's own acknowledgements cannot tell it that: a reader
  // removed at the end of its lease counts as having acknowledged everything.
  bool keep = false;
  dds::Topic* ack_topic = nullptr;
  dds::DataWriter* ack_writer = nullptr;  // reader side
  dds::DataReader* ack_reader = nullptr;  // writer side
  std::unique_ptr<dds::DataReaderListener> ack_listener;
  std::string writer_handle;  // writer side: this writer's instance handle, as acknowledgements name it
  std::uint64_t taken = 0;    // writer side: the reader has taken every message below this (guarded by mutex)
  std::condition_variable taken_changed;
};

class DdsSession : public dds::DomainParticipantListener {
 public:
  ~DdsSession() override { shutdown(); }

  std::vector<std::unique_ptr<CrossingEdge>> edges;
  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;
  DdsSettings settings;
  std::string partition;

  mutable std::mutex mutex;
  std::string error;  // first problem seen (mismatch, peer lost, corrupt, gap)
  std::vector<std::string> remote_locators;

  // The control topic (only when an edge of this partition is best effort).
  dds::Topic* control_topic = nullptr;
  dds::DataWriter* control_writer = nullptr;
  dds::DataReader* control_reader = nullptr;
  std::unique_ptr<dds::DataReaderListener> control_listener;
  std::set<std::string> ready_partitions;  // guarded by mutex

  void send_control(const std::string& text) {
    ControlMessage m{text};
    control_writer->write(&m);
  }

  void on_control(const std::string& text) {
    std::istringstream in(text);
    std::string verb, a;
    in >> verb >> a;
    if (verb == "ready") {
      std::lock_guard lock(mutex);
      ready_partitions.insert(a);
      return;
    }
    std::uint64_t last = 0;
    if (verb != "eos" || !(in >> last)) return;
    for (auto& e : edges) {
      if (e->outgoing || e->topic != a) continue;
      std::function<void()> waker;
      {
        std::lock_guard lock(e->mutex);
        e->control_eos = last;
        waker = e->waker;
      }
      if (waker) waker();
    }
  }

  void fail(const std::string& message) {
    std::vector<std::function<void()>> wakers;
    {
      std::lock_guard lock(mutex);
      if (!error.empty()) return;
      error = message;
    }
    for (auto& e : edges) {
      std::lock_guard lock(e->mutex);
      if (e->waker) wakers.push_back(e->waker);
    }
    for (auto& w : wakers) w();
  }

  std::string first_error() const {
    std::lock_guard lock(mutex);
    return error;
  }

  void check_type(const std::string& topic, const std::string& type_name, const std::string& remote) {
    for (auto& e : edges) {
      if (e->topic != topic || e->dds_type == type_name) continue;
      const auto hash_at = type_name.rfind('#');
      const std::string theirs = hash_at == std::string::npos ? type_name : type_name.substr(hash_at + 1);
      fail("edge '" + e->label + "' (partition '" + partition + "' <-> '" + e->peer_partition + "'): message type " +
           std::string(e->type->name) + " has definition hash " + hex64(e->type->hash) + " here but " + theirs + " in " + remote +
           "; both sides must be built from the same schemas/idl");
    }
  }

  void on_publisher_discovery(dds::DomainParticipant*, rtps::WriterDiscoveryInfo&& info) override {
    if (info.status == rtps::WriterDiscoveryInfo::DISCOVERED_WRITER) {
      check_type(info.info.topicName().to_string(), info.info.typeName().to_string(), "a remote writer");
    }
  }
  void on_subscriber_discovery(dds::DomainParticipant*, rtps::ReaderDiscoveryInfo&& info) override {
    if (info.status == rtps::ReaderDiscoveryInfo::DISCOVERED_READER) {
      check_type(info.info.topicName().to_string(), info.info.typeName().to_string(), "a remote reader");
    }
  }
  void on_participant_discovery(dds::DomainParticipant*, rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status != rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT) return;
    std::lock_guard lock(mutex);
    auto add = [&](const rtps::Locator_t& l) {
      std::ostringstream s;
      s << l;
      remote_locators.push_back(s.str());
    };
    for (const auto& l : info.info.metatraffic_locators.unicast) add(l);
    for (const auto& l : info.info.metatraffic_locators.multicast) add(l);
    for (const auto& l : info.info.default_locators.unicast) add(l);
    for (const auto& l : info.info.default_locators.multicast) add(l);
  }

  void shutdown() {
    if (participant == nullptr) return;
    // A kept edge's last acknowledgement (its end of stream taken) lets the writing partition end.
    for (auto& e : edges) {
      if (e->ack_writer != nullptr) e->ack_writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(1, 0));
    }
    participant->delete_contained_entities();  // type supports are owned (shared) by the participant
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
    participant = nullptr;
  }
};

namespace {

// Endpoint listeners: matching, peer loss and data arrival.
class WriterListener : public dds::DataWriterListener {
 public:
  WriterListener(DdsSession& session, CrossingEdge& edge) : session_(session), edge_(edge) {}
  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& status) override {
    bool lost = false;
    {
      std::lock_guard lock(edge_.mutex);
      edge_.matched = status.current_count;
      if (status.current_count > 0) edge_.ever_matched = true;
      lost = status.current_count_change < 0 && status.current_count == 0 && !edge_.end_of_stream;
      if (lost) {
        edge_.peer_lost = true;
        edge_.lost_since = Clock::now();
      }
      if (status.current_count > 0) edge_.peer_lost = false;  // back (on_peer_lost: wait)
    }
    if (lost && !session_.settings.wait_for_lost_peer) {
      session_.fail("edge '" + edge_.label + "': the reader in partition '" + edge_.peer_partition +
                    "' went away before end of stream");
    }
  }

 private:
  DdsSession& session_;
  CrossingEdge& edge_;
};

class ReaderListener : public dds::DataReaderListener {
 public:
  ReaderListener(DdsSession& session, CrossingEdge& edge) : session_(session), edge_(edge) {}
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& status) override {
    bool lost = false;
    std::function<void()> waker;
    {
      std::lock_guard lock(edge_.mutex);
      edge_.matched = status.current_count;
      if (status.current_count > 0) edge_.ever_matched = true;
      lost = status.current_count_change < 0 && status.current_count == 0 && !edge_.end_of_stream;
      if (lost) {
        edge_.peer_lost = true;
        edge_.lost_since = Clock::now();
      }
      waker = edge_.waker;
    }
    // The writer may have gone after its end-of-stream reached our history but before the proxy took
    // it: the proxy drains what arrived before it decides the peer was lost.
    if (waker) waker();
  }
  void on_data_available(dds::DataReader*) override {
    std::function<void()> waker;
    {
      std::lock_guard lock(edge_.mutex);
      waker = edge_.waker;
    }
    if (waker) waker();
  }

 private:
  DdsSession& session_;
  CrossingEdge& edge_;
};

// A reader of a text topic (the control topic, a kept edge's acknowledgement topic): every valid
// sample's text goes to `on_text`.
class TextListener : public dds::DataReaderListener {
 public:
  explicit TextListener(std::function<void(const std::string&)> on_text) : on_text_(std::move(on_text)) {}
  void on_data_available(dds::DataReader* reader) override {
    ControlMessage m;
    dds::SampleInfo info;
    while (reader->take_next_sample(&m, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) on_text_(m.text);
    }
  }

 private:
  std::function<void(const std::string&)> on_text_;
};

// Writer side of a kept edge's acknowledgement topic: "<writer handle> <n>" says the reader has taken
// every message below n from that writer (a reader may still report on a writer of an earlier run).
void on_acknowledgement(CrossingEdge& edge, const std::string& text) {
  std::istringstream in(text);
  std::string handle;
  std::uint64_t taken = 0;
  if (!(in >> handle >> taken)) return;
  std::lock_guard lock(edge.mutex);
  if (handle != edge.writer_handle || taken <= edge.taken) return;
  edge.taken = taken;
  edge.taken_changed.notify_all();
}

eprosima::fastrtps::Duration_t duration_of(double seconds) {
  const auto s = static_cast<std::int32_t>(seconds);
  return eprosima::fastrtps::Duration_t(s, static_cast<std::uint32_t>((seconds - s) * 1e9));
}

/// The largest message an edge expects: its input's max_message_bytes, else the dds: section's.
std::uint64_t edge_bytes(const CrossingEdge& c, const DdsSettings& d) {
  return c.edge->max_message_bytes != 0 ? c.edge->max_message_bytes : d.max_message_bytes;
}

// ---------------------------------------------------------------------------------------------------
// Proxy stages

std::string seconds_text(double seconds) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", seconds);
  return buffer;
}

/// dds.writer: forwards every message of its input to the edge's DataWriter; end-of-stream at close.
///
/// A block edge with on_peer_lost: wait keeps every message its reader may not have: its writer is
/// TRANSIENT_LOCAL with a KEEP_ALL history of 2 * (depth + 1), so a reader that comes back (after a
/// link outage longer than the participant lease, or a restarted partition) gets the history again,
/// and the reader drops what it already had by the edge sequence. A full KEEP_ALL history makes room
/// by removing its oldest sample, which Fast DDS does as soon as no matched reader still needs it:
/// once the lease of a lost reader has run out, also one it never received. So message n is written
/// only when the reader has reported (acknowledgement topic, CrossingEdge::keep) that it took every
/// message below n - depth: the history then still holds the depth + 1 messages before the reader's
/// position (a restarted reader gets again what its predecessor took but may not have processed), and
/// nothing it has not taken. Nothing is written while the reader is lost (up to peer_timeout_s, then
/// the run fails naming the edge). Fast DDS's wait_for_acknowledgments cannot stand in for the
/// report: at a reader's removal it returns "all acknowledged" before the matched count drops, and a
/// writer that trusted it removed messages the reader never had (issue 23: "messages 27 to 49 ... lost
/// on a reliable edge" after a 10 s outage on a loaded machine).
class WriterProxy : public Stage {
 public:
  WriterProxy(std::shared_ptr<DdsSession> session, CrossingEdge* edge)
      : session_(std::move(session)),
        edge_(edge),
        keep_unacknowledged_(edge_->keep),
        window_(edge_->edge->depth + 1) {}

  Status process(Context& ctx) override {
    const Packet* p = ctx.packet("in");
    if (p == nullptr) return Status::ok();
    if (!warned_ && p->type != nullptr && p->type->wire_size != nullptr) {
      const std::uint64_t bytes = p->type->wire_size(p->payload.get()), limit = edge_bytes(*edge_, session_->settings);
      if (bytes > limit) {
        warned_ = true;
        ctx.log_warn("edge '" + edge_->label + "': a message of " + std::to_string(bytes) + " bytes exceeds its max_message_bytes (" +
                     std::to_string(limit) + "); such messages are sent in fragments, much slower: raise the input's max_message_bytes");
      }
    }
    return write(Sample{next_++, false, *p});
  }

  void close() override {
    Sample eos{next_++, true, Packet{}};
    eos.packet.type = edge_->type;
    if (!keep_unacknowledged_) {
      std::lock_guard lock(edge_->mutex);
      edge_->end_of_stream = true;  // a reader leaving after this is no loss
    }
    if (!write(eos).is_ok()) return;
    if (edge_->edge->best_effort) {
      // Nothing acknowledges a best-effort sample: the end of stream also goes over the reliable
      // control topic, with the last sequence, and stays until the reader has it.
      session_->send_control("eos " + edge_->topic + " " + std::to_string(eos.edge_sequence));
      session_->control_writer->wait_for_acknowledgments(duration_of(session_->settings.peer_timeout_s));
    } else if (!keep_unacknowledged_) {
      edge_->writer->wait_for_acknowledgments(duration_of(session_->settings.peer_timeout_s));
    } else {
      // Done when the reader reports that it took the end of stream (a lost reader that comes back
      // within peer_timeout_s gets it from the history).
      auto deadline = Clock::now() + std::chrono::duration<double>(session_->settings.peer_timeout_s);
      std::unique_lock lock(edge_->mutex);
      while (edge_->taken <= eos.edge_sequence && Clock::now() < deadline && session_->first_error().empty()) {
        if (edge_->peer_lost) {
          lock.unlock();
          const bool back = wait_for_reader().is_ok();
          lock.lock();
          if (!back) break;
          deadline = Clock::now() + std::chrono::duration<double>(session_->settings.peer_timeout_s);
        }
        edge_->taken_changed.wait_for(lock, std::chrono::milliseconds(10));
      }
      edge_->end_of_stream = true;
    }
  }

 private:
  // on_peer_lost: wait: returns once the reader is matched again, or fails after peer_timeout_s.
  // `waited` says whether the reader was lost meanwhile.
  Status wait_for_reader(bool* waited = nullptr) {
    for (;;) {
      if (const std::string error = session_->first_error(); !error.empty()) return Status::error(error);
      Clock::time_point since;
      {
        std::lock_guard lock(edge_->mutex);
        if (!edge_->peer_lost) return Status::ok();
        since = edge_->lost_since;
      }
      if (waited) *waited = true;
      if (Clock::now() - since > std::chrono::duration<double>(session_->settings.peer_timeout_s)) {
        return Status::error("edge '" + edge_->label + "': the reader in partition '" + edge_->peer_partition +
                             "' went away and did not come back within " + seconds_text(session_->settings.peer_timeout_s) +
                             " s (dds.peer_timeout_s)");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  Status write(Sample sample) {
    auto deadline = Clock::now() + std::chrono::duration<double>(session_->settings.peer_timeout_s);
    for (;;) {
      const std::string error = session_->first_error();
      if (!error.empty()) return Status::error(error);
      bool may_write = true;
      if (keep_unacknowledged_) {
        bool waited = false;
        if (Status s = wait_for_reader(&waited); !s.is_ok()) return s;
        if (waited) deadline = Clock::now() + std::chrono::duration<double>(session_->settings.peer_timeout_s);
        // At most window_ messages beyond what the reader took: the history (2 * window_) then still
        // holds the window_ messages before it, which a restarted reader may not have processed.
        std::unique_lock lock(edge_->mutex);
        const auto ahead = [&] { return sample.edge_sequence < edge_->taken + window_; };
        if (!ahead()) edge_->taken_changed.wait_for(lock, std::chrono::milliseconds(10), [&] { return ahead() || edge_->peer_lost; });
        may_write = ahead() && !edge_->peer_lost;
      }
      // write() returns false when the history stayed full for max_blocking_time: the reader is full,
      // which is backpressure. Give up only if it accepted nothing for a whole peer timeout.
      if (may_write && edge_->writer->write(&sample)) return Status::ok();
      if (Clock::now() > deadline) {
        return Status::error("edge '" + edge_->label + "': the reader in partition '" + edge_->peer_partition + "' accepted nothing for " +
                             seconds_text(session_->settings.peer_timeout_s) + " s (dds.peer_timeout_s)");
      }
    }
  }

  std::shared_ptr<DdsSession> session_;
  CrossingEdge* edge_;
  const bool keep_unacknowledged_;  // block edge with on_peer_lost: wait
  const std::uint64_t window_;      // depth + 1; the writer's history is twice that
  std::uint64_t next_ = 0;
  bool warned_ = false;
};

/// dds.reader: a source fed by the edge's DataReader; ends at the peer's end-of-stream.
class ReaderProxy : public Stage {
 public:
  ReaderProxy(std::shared_ptr<DdsSession> session, CrossingEdge* edge)
      : session_(std::move(session)), edge_(edge), ack_step_(std::max<std::uint64_t>(1, (edge_->edge->depth + 1) / 2)) {}

  Status process(Context& ctx) override {
    if (!registered_) {
      std::lock_guard lock(edge_->mutex);
      edge_->waker = ctx.waker();
      registered_ = true;
    }
    if (const std::string error = session_->first_error(); !error.empty()) return Status::error(error);
    Sample sample;
    dds::SampleInfo info;
    // Samples are decoded when taken; one that does not decode is dropped by Fast DDS and counted by
    // the type support.
    auto corrupt = [&]() -> std::optional<Status> {
      std::string why;
      if (edge_->type_support->corrupt(&why) == 0) return std::nullopt;
      return Status::error("edge '" + edge_->label + "': a sample from partition '" + edge_->peer_partition +
                           "' could not be decoded (" + why + ")");
    };
    if (auto bad = corrupt()) return *bad;
    sample.pool = &pool_;
    while (edge_->reader->take_next_sample(&sample, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (auto bad = corrupt()) return *bad;
      if (pool_.fresh != fresh_counted_) {
        // Decodes that found no kept payload free (one still held downstream) and allocated one.
        ctx.count("dds_payloads_allocated", static_cast<std::int64_t>(pool_.fresh - fresh_counted_));
        fresh_counted_ = pool_.fresh;
      }
      if (!info.valid_data) continue;
      const bool block = edge_->edge->policy == QueuePolicy::kBlock;
      if (!writer_ || *writer_ != info.publication_handle) {
        // The first sample, or one of another writer: the peer partition was started again (its
        // edge sequence starts again). With on_peer_lost: wait a reader may also join an edge late, as
        // a restarted partition does: what came before went to the partition's earlier run.
        const bool first = !writer_;
        writer_ = info.publication_handle;
        if (!first || (sample.edge_sequence != 0 && session_->settings.wait_for_lost_peer)) {
          ctx.count("dds_rejoins");
          ctx.log_warn("edge '" + edge_->label + "': " + (first ? "joined" : "a restarted writer in partition '" + edge_->peer_partition + "' rejoined") +
                       " at message " + std::to_string(sample.edge_sequence));
          expected_ = sample.edge_sequence;
        }
      } else if (block && sample.edge_sequence < expected_) {
        // The writer's history sent again to a reader that came back (TRANSIENT_LOCAL): already passed on.
        ctx.count("dds_duplicates");
        continue;
      }
      if (sample.edge_sequence != expected_) {
        if (block || sample.edge_sequence < expected_) {
          return Status::error("edge '" + edge_->label + "': messages " + std::to_string(expected_) + " to " +
                               std::to_string(sample.edge_sequence) + " from partition '" + edge_->peer_partition +
                               "' were lost on a reliable edge");
        }
        ctx.count("dds_dropped", static_cast<std::int64_t>(sample.edge_sequence - expected_));
      }
      expected_ = sample.edge_sequence + 1;
      acknowledge(sample.end_of_stream);
      if (sample.end_of_stream) {
        std::lock_guard lock(edge_->mutex);
        edge_->end_of_stream = true;
        return Status::stop();
      }
      ctx.emit_packet("out", std::move(sample.packet));
      // One message per firing: the engine applies backpressure between firings. With nothing more
      // to take the proxy waits for the listener's wake-up instead of firing once more to find out:
      // that empty firing ran before the consumer did (the engine refires a source first), in every
      // round trip of a ping-pong. A sample that arrives meanwhile wakes it (the engine keeps a wake
      // that comes during a firing). A kept or best-effort edge takes the empty firing: it reports
      // "all taken" to a waiting writer, or looks for an end of stream sent on the control topic.
      if (!edge_->keep && !edge_->edge->best_effort && edge_->reader->get_unread_count() == 0) return Status::wait();
      return Status::ok();
    }
    if (auto bad = corrupt()) return *bad;
    acknowledge(true);  // all taken: tell the writer, which may be waiting for it
    std::optional<std::uint64_t> control_eos;
    {
      std::lock_guard lock(edge_->mutex);
      control_eos = edge_->control_eos;
    }
    if (control_eos) {
      // A best-effort edge has ended (the control topic said so) but its end-of-stream sample has not
      // come: samples still in flight get a moment, then what never came counts as dropped.
      if (!eos_announced_) eos_announced_ = Clock::now();
      if (Clock::now() - *eos_announced_ < std::chrono::milliseconds(200)) {
        ctx.fire_again_after(std::chrono::milliseconds(10));
        return Status::ok();
      }
      if (*control_eos > expected_) ctx.count("dds_dropped", static_cast<std::int64_t>(*control_eos - expected_));
      std::lock_guard lock(edge_->mutex);
      edge_->end_of_stream = true;
      return Status::stop();
    }
    {
      std::lock_guard lock(edge_->mutex);
      if (edge_->peer_lost && session_->settings.wait_for_lost_peer && edge_->matched > 0) edge_->peer_lost = false;
      if (edge_->peer_lost && !session_->settings.wait_for_lost_peer) {
        return Status::error("edge '" + edge_->label + "': the writer in partition '" + edge_->peer_partition +
                             "' went away before end of stream");
      }
      // Waiting for a lost peer (on_peer_lost: wait) ends when the run is stopped, or after peer_timeout_s.
      if (edge_->peer_lost && ctx.stop_requested()) return Status::stop();
      if (edge_->peer_lost) {
        if (Clock::now() - edge_->lost_since > std::chrono::duration<double>(session_->settings.peer_timeout_s)) {
          return Status::error("edge '" + edge_->label + "': the writer in partition '" + edge_->peer_partition +
                               "' went away and did not come back within " + seconds_text(session_->settings.peer_timeout_s) +
                               " s (dds.peer_timeout_s)");
        }
        ctx.fire_again_after(std::chrono::milliseconds(100));
        return Status::ok();
      }
    }
    if (edge_->keep && writer_) {
      // A kept edge's writer may be waiting for this reader's report. One that did not reach it (seen
      // once in 29 restarts: a restarted writer heard nothing of the 17 messages its reader took) is
      // repeated every 500 ms while the reader has nothing to take.
      if (Clock::now() - acked_at_ >= kAckRepeat) acknowledge(true, /*again=*/true);
      ctx.fire_again_after(kAckRepeat);
      return Status::ok();
    }
    return Status::wait();
  }

 private:
  std::shared_ptr<DdsSession> session_;
  CrossingEdge* edge_;
  DdsPayloadPool pool_;  // decoded payloads, reused once downstream let go of them
  std::uint64_t fresh_counted_ = 0;  // of pool_.fresh, already counted as dds_payloads_allocated
  std::uint64_t expected_ = 0;
  // A kept edge (CrossingEdge::keep): reports on the acknowledgement topic that every message below
  // expected_ was taken, every ack_step_ messages, at the end of stream and whenever the history is
  // empty (the writer may be waiting for it).
  void acknowledge(bool now, bool again = false) {
    if (!edge_->keep || !writer_) return;
    const bool other_writer = !acked_writer_ || *acked_writer_ != *writer_;
    if (!again && !other_writer && (now ? expected_ == acked_ : expected_ < acked_ + ack_step_)) return;
    ControlMessage m{handle_text(*writer_) + " " + std::to_string(expected_)};
    edge_->ack_writer->write(&m);
    acked_writer_ = writer_;
    acked_ = expected_;
    acked_at_ = Clock::now();
  }
  static constexpr std::chrono::milliseconds kAckRepeat{500};
  Clock::time_point acked_at_{};

  std::optional<dds::InstanceHandle_t> writer_;  // the writer of the samples so far
  const std::uint64_t ack_step_;
  std::optional<dds::InstanceHandle_t> acked_writer_;  // the last acknowledgement: its writer and position
  std::uint64_t acked_ = 0;
  bool registered_ = false;
  std::optional<Clock::time_point> eos_announced_;
};

std::string sanitize(std::string s) {
  for (char& c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' || c == '/')) c = '_';
  }
  return s;
}

// Shared-memory sizes of a partition's participant, from its crossing edges. Fast DDS allocates a
// message's buffer in the sending participant's segment, so the segment holds two messages of each
// edge the partition writes (one being read, one being written) and room for discovery traffic; the
// largest message bounds the transport's message size (larger ones would be sent in fragments).
ShmSizes shm_sizes(const std::vector<std::unique_ptr<CrossingEdge>>& edges, const DdsSettings& d) {
  constexpr std::uint64_t kSlack = 64u << 10, kLimit = 0xFFFFFFFFull >> 1;
  ShmSizes s{1u << 20, 0};
  for (const auto& c : edges) {
    const std::uint64_t bytes = edge_bytes(*c, d) + kSlack;
    s.max_message = std::max(s.max_message, bytes);
    if (c->outgoing) s.segment += 2 * bytes;
  }
  if (s.max_message == 0) s.max_message = d.max_message_bytes + kSlack;
  s.segment = std::max(s.segment, s.max_message + (1u << 20));
  return ShmSizes{std::min(s.segment, kLimit), std::min(s.max_message, kLimit)};
}

}  // namespace

dds::DomainParticipantQos participant_qos(const DdsSettings& d, const std::string& name, const ShmSizes& sizes) {
  dds::DomainParticipantQos q = dds::PARTICIPANT_QOS_DEFAULT;
  q.name(name);
  q.transport().use_builtin_transports = false;
  if (d.transport == "shm" || d.transport == "shm+udp") {
    auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    // Sized from the edges' largest messages: the 512 KiB default makes MiB messages tens of times slower.
    shm->segment_size(static_cast<std::uint32_t>(sizes.segment));
    shm->max_message_size(static_cast<std::uint32_t>(sizes.max_message));
    q.transport().user_transports.push_back(shm);
  }
  if (d.transport == "udp" || d.transport == "shm+udp") {
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList = d.interfaces;
    // Initial peers without a port are tried on the ports of participant ids 0..range-1: allow many
    // partitions (and other participants) per host. Multicast discovery is not relied on: loopback has
    // no multicast by default.
    udp->maxInitialPeersRange = 32;
    udp->sendBufferSize = 4u << 20;
    udp->receiveBufferSize = 4u << 20;
    q.transport().user_transports.push_back(udp);
    for (const auto& peer : d.initial_peers) {
      rtps::Locator_t locator;
      locator.kind = LOCATOR_KIND_UDPv4;
      eprosima::fastrtps::rtps::IPLocator::setIPv4(locator, peer);
      q.wire_protocol().builtin.initialPeersList.push_back(locator);
    }
  }
  // A peer that dies is noticed within about two seconds.
  q.wire_protocol().builtin.discovery_config.leaseDuration = duration_of(2.0);
  q.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod = duration_of(0.5);
  return q;
}

std::string dds_session_error(const DdsSession& session) { return session.first_error(); }

std::vector<std::string> dds_session_locators(const DdsSession& session) {
  std::lock_guard lock(session.mutex);
  return session.remote_locators;
}

namespace {

// The steps of plan_partition, in order.

void check_partition_exists(const GraphModel& graph, const std::string& partition) {
  std::vector<std::string> names;
  for (const auto& s : graph.stages) {
    if (std::find(names.begin(), names.end(), s.partition) == names.end()) names.push_back(s.partition);
  }
  if (std::find(names.begin(), names.end(), partition) == names.end()) {
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
    throw std::invalid_argument("the graph has no partition '" + partition + "' (its partitions: " + list + ")");
  }
}

// The partition's own stages (in the graph's order) and the edges between them go into `m`; each edge
// with one end here becomes a crossing edge of the session, on a topic of this graph and run. Returns
// each graph stage's index in `m` (-1 for stages of other partitions).
std::vector<std::size_t> split_graph(const GraphModel& graph, const std::string& partition, const std::string& prefix, GraphModel& m,
                                     DdsSession& session) {
  m.file = graph.file;
  m.name = graph.name;
  m.dds = graph.dds;
  m.graph_stage_ids = graph.graph_stage_ids;
  std::vector<std::size_t> local(graph.stages.size(), static_cast<std::size_t>(-1));
  for (std::size_t i = 0; i < graph.stages.size(); ++i) {
    if (graph.stages[i].partition != partition) continue;
    local[i] = m.stages.size();
    m.stages.push_back(graph.stages[i]);
  }
  for (const auto& e : graph.edges) {
    const auto& from = graph.stages[e.from_stage];
    const auto& to = graph.stages[e.to_stage];
    const bool out = from.partition == partition, in = to.partition == partition;
    if (out && in) {
      EdgeModel copy = e;
      copy.from_stage = local[e.from_stage];
      copy.to_stage = local[e.to_stage];
      m.edges.push_back(copy);
      continue;
    }
    if (!out && !in) continue;
    auto crossing = std::make_unique<CrossingEdge>();
    CrossingEdge& c = *crossing;
    c.label = from.id + "." + from.contract.outputs[e.from_port].name + " -> " + to.id + "." + to.contract.inputs[e.to_port].name;
    c.topic = prefix + from.id + "." + from.contract.outputs[e.from_port].name + "->" + to.id + "." + to.contract.inputs[e.to_port].name;
    c.peer_partition = out ? to.partition : from.partition;
    c.outgoing = out;
    c.edge = &e;
    session.edges.push_back(std::move(crossing));
  }
  return local;
}

// The run-time description of each crossing type, from any port of the graph that names it (a
// generic stage's "any" port has none; the type it carries is declared concretely somewhere upstream).
void resolve_crossing_types(const GraphModel& graph, const std::string& partition, DdsSession& session) {
  auto find_type = [&](const std::string& name) -> const TypeInfo* {
    for (const auto& s : graph.stages) {
      for (const auto* ports : {&s.contract.inputs, &s.contract.outputs}) {
        for (const auto& p : *ports) {
          if (p.info != nullptr && p.type == name) return p.info;
        }
      }
    }
    return nullptr;
  };
  for (auto& c : session.edges) {
    c->type = find_type(c->edge->type);
    if (c->type == nullptr || c->type->wire_write == nullptr) {
      throw std::invalid_argument("edge '" + c->label + "' crosses from partition '" + (c->outgoing ? partition : c->peer_partition) +
                                  "' to '" + (c->outgoing ? c->peer_partition : partition) + "' but its type " + c->edge->type +
                                  " has no schema: only types defined in schemas/idl can cross a process boundary");
    }
    c->dds_type = "sgflow:" + std::string(c->type->name) + "#" + hex64(c->type->hash);
  }
}

void create_participant(const GraphModel& graph, DdsSession& session) {
  // Partitions of one process (tests, benchmarks) must behave as separate processes do: Fast DDS's
  // intra-process shortcut bypasses the reader's resource limits that carry backpressure.
  {
    eprosima::fastrtps::LibrarySettingsAttributes library;
    library.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
    eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(library);
  }
  auto* factory = dds::DomainParticipantFactory::get_instance();
  // The session listens for discovery (schema checks); DATA_ON_READERS would take data callbacks away
  // from the readers' own listeners.
  dds::StatusMask mask = dds::StatusMask::all();
  mask >> dds::StatusMask::data_on_readers();
  const std::string participant_name = "sgflow/" + graph.name + "/" + session.partition + "/" + std::to_string(::getpid());
  if (!graph.dds.profile.empty()) {
    if (factory->load_XML_profiles_file(graph.dds.profile) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      throw std::invalid_argument("dds: cannot load the XML profile " + graph.dds.profile);
    }
    session.participant = factory->create_participant_with_profile(session.settings.domain, "sgflow", &session, mask);
  } else {
    session.participant = factory->create_participant(session.settings.domain, participant_qos(graph.dds, participant_name, shm_sizes(session.edges, graph.dds)),
                                                       &session,
                                                       mask);
  }
  if (session.participant == nullptr) throw std::runtime_error("dds: cannot create the domain participant (see the Fast DDS log above)");
  session.publisher = session.participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  session.subscriber = session.participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
}

}  // namespace

// Reliability, history and resource limits of an edge's endpoints, from its queue policy and depth.
dds::DataWriterQos edge_writer_qos(const EdgeModel& edge, bool keep_for_lost_peer) {
  const bool block = edge.policy == QueuePolicy::kBlock;
  const bool best_effort = edge.best_effort;  // never with block (the loader refuses it)
  const auto depth = static_cast<std::int32_t>(edge.depth);
  dds::DataWriterQos q = dds::DATAWRITER_QOS_DEFAULT;
  q.reliability().kind = best_effort ? dds::BEST_EFFORT_RELIABILITY_QOS : dds::RELIABLE_RELIABILITY_QOS;
  q.reliability().max_blocking_time = duration_of(0.1);
  // With on_peer_lost: wait, a block edge's reader that comes back (or a restarted one) gets again what
  // the history holds. Only then: TRANSIENT_LOCAL halves a block edge's rate of small messages.
  q.durability().kind = block && keep_for_lost_peer ? dds::TRANSIENT_LOCAL_DURABILITY_QOS : dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = block ? dds::KEEP_ALL_HISTORY_QOS : dds::KEEP_LAST_HISTORY_QOS;
  // Room for the end-of-stream sample behind the newest message; a kept edge's writer also holds the
  // depth + 1 messages before the reader's position (WriterProxy).
  const std::int32_t samples = (depth + 1) * (block && keep_for_lost_peer ? 2 : 1);
  q.history().depth = samples;
  q.resource_limits().max_samples = samples;
  q.resource_limits().max_instances = 1;
  q.resource_limits().max_samples_per_instance = samples;
  q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
  q.reliable_writer_qos().times.heartbeatPeriod = duration_of(0.02);
  q.reliable_writer_qos().times.nackResponseDelay = duration_of(0);
  q.data_sharing().off();
  return q;
}

dds::DataReaderQos edge_reader_qos(const EdgeModel& edge, bool keep_for_lost_peer) {
  const bool block = edge.policy == QueuePolicy::kBlock;
  const bool best_effort = edge.best_effort;
  const auto depth = static_cast<std::int32_t>(edge.depth);
  dds::DataReaderQos q = dds::DATAREADER_QOS_DEFAULT;
  q.reliability().kind = best_effort ? dds::BEST_EFFORT_RELIABILITY_QOS : dds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind = block && keep_for_lost_peer ? dds::TRANSIENT_LOCAL_DURABILITY_QOS : dds::VOLATILE_DURABILITY_QOS;
  q.history().kind = block ? dds::KEEP_ALL_HISTORY_QOS : dds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = depth + 1;  // room for the end-of-stream sample behind the newest message
  q.resource_limits().max_samples = depth + 1;
  q.resource_limits().max_instances = 1;
  q.resource_limits().max_samples_per_instance = depth + 1;
  q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
  q.reliable_reader_qos().times.heartbeatResponseDelay = duration_of(0);
  q.data_sharing().off();
  return q;
}

namespace {

// One topic, type and endpoint (a writer for an outgoing edge, a reader for an incoming one) per crossing edge.
void create_edge_endpoints(DdsSession& session) {
  std::map<std::string, dds::TypeSupport> registered;
  bool control_type = false;
  for (auto& c : session.edges) {
    if (!registered.count(c->dds_type)) {
      auto* support = new PacketType(c->type, c->dds_type);
      dds::TypeSupport ts(support);
      ts.register_type(session.participant);
      registered.emplace(c->dds_type, ts);
    }
    c->type_support = static_cast<PacketType*>(registered.at(c->dds_type).get());
    c->topic_entity = session.participant->create_topic(c->topic, c->dds_type, dds::TOPIC_QOS_DEFAULT);
    if (c->outgoing) {
      c->writer_listener = std::make_unique<WriterListener>(session, *c);
      c->writer = session.publisher->create_datawriter(c->topic_entity, edge_writer_qos(*c->edge, session.settings.wait_for_lost_peer), c->writer_listener.get());
      if (c->writer == nullptr) throw std::runtime_error("dds: cannot create the writer of edge '" + c->label + "'");
    } else {
      c->reader_listener = std::make_unique<ReaderListener>(session, *c);
      c->reader = session.subscriber->create_datareader(c->topic_entity, edge_reader_qos(*c->edge, session.settings.wait_for_lost_peer), c->reader_listener.get());
      if (c->reader == nullptr) throw std::runtime_error("dds: cannot create the reader of edge '" + c->label + "'");
    }
    c->keep = c->edge->policy == QueuePolicy::kBlock && session.settings.wait_for_lost_peer;
    if (!c->keep) continue;
    // The acknowledgement topic: the reader's latest report, to a writer that (re)matches too.
    if (!control_type) {
      dds::TypeSupport ts(new ControlType());
      ts.register_type(session.participant);
      control_type = true;
    }
    c->ack_topic = session.participant->create_topic(c->topic + "/_ack", "sgflow:control", dds::TOPIC_QOS_DEFAULT);
    if (c->ack_topic == nullptr) throw std::runtime_error("dds: cannot create the acknowledgement topic of edge '" + c->label + "'");
    if (c->outgoing) {
      c->writer_handle = handle_text(c->writer->get_instance_handle());
      dds::DataReaderQos rq = dds::DATAREADER_QOS_DEFAULT;
      rq.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
      rq.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      rq.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      rq.history().depth = 1;
      rq.reliable_reader_qos().times.heartbeatResponseDelay = duration_of(0);
      rq.data_sharing().off();
      c->ack_listener = std::make_unique<TextListener>([edge = c.get()](const std::string& text) { on_acknowledgement(*edge, text); });
      c->ack_reader = session.subscriber->create_datareader(c->ack_topic, rq, c->ack_listener.get());
    } else {
      dds::DataWriterQos wq = dds::DATAWRITER_QOS_DEFAULT;
      wq.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
      wq.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
      wq.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      wq.history().depth = 1;
      wq.reliable_writer_qos().times.heartbeatPeriod = duration_of(0.02);
      wq.reliable_writer_qos().times.nackResponseDelay = duration_of(0);
      wq.data_sharing().off();
      c->ack_writer = session.publisher->create_datawriter(c->ack_topic, wq);
    }
    if (c->ack_reader == nullptr && c->ack_writer == nullptr) {
      throw std::runtime_error("dds: cannot create the acknowledgement endpoint of edge '" + c->label + "'");
    }
  }
}

// The control topic of a graph with best-effort edges: "ready" and end-of-stream announcements.
void create_control_topic(DdsSession& session, const std::string& prefix) {
  static const std::string kControlType = "sgflow:control";
  dds::TypeSupport ts(new ControlType());
  ts.register_type(session.participant);
  session.control_topic = session.participant->create_topic(prefix + "_control", kControlType, dds::TOPIC_QOS_DEFAULT);
  dds::DataWriterQos wq = dds::DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  wq.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;  // a partition that matches late still hears "ready"
  wq.history().kind = dds::KEEP_ALL_HISTORY_QOS;
  wq.reliable_writer_qos().times.heartbeatPeriod = duration_of(0.02);
  wq.reliable_writer_qos().times.nackResponseDelay = duration_of(0);
  wq.data_sharing().off();
  session.control_writer = session.publisher->create_datawriter(session.control_topic, wq);
  dds::DataReaderQos rq = dds::DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
  rq.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
  rq.history().kind = dds::KEEP_ALL_HISTORY_QOS;
  rq.reliable_reader_qos().times.heartbeatResponseDelay = duration_of(0);
  rq.data_sharing().off();
  session.control_listener = std::make_unique<TextListener>([&session](const std::string& text) { session.on_control(text); });
  session.control_reader = session.subscriber->create_datareader(session.control_topic, rq, session.control_listener.get());
  if (session.control_writer == nullptr || session.control_reader == nullptr) throw std::runtime_error("dds: cannot create the control topic's endpoints");
}

// Proxy stages, wired like the edges they replace: a writer consumes what the edge's producer emits
// here, a reader feeds the edge's consumer here.
void add_proxies(const GraphModel& graph, const std::string& partition, const std::shared_ptr<DdsSession>& session,
                 const std::vector<std::size_t>& local, PartitionPlan& plan) {
  GraphModel& m = plan.model;
  for (auto& c : session->edges) {
    CrossingEdge* raw = c.get();
    Contract contract;
    StageModel proxy;
    proxy.graph_index = graph.stages.size();  // not a stage of the graph: never an origin
    proxy.partition = partition;
    auto descriptor = std::make_unique<StageDescriptor>();
    if (c->outgoing) {
      contract.doc = "DDS writer of edge " + c->label;
      contract.inputs.push_back(PortSpec{"in", c->edge->type, "messages to send", false, {}, c->type});
      descriptor->type = "dds.writer";
      descriptor->create = [session, raw]() -> std::unique_ptr<Stage> { return std::make_unique<WriterProxy>(session, raw); };
      proxy.id = "dds_writer[" + c->label + "]";
      proxy.output_types = {};
    } else {
      contract.doc = "DDS reader of edge " + c->label;
      contract.outputs.push_back(PortSpec{"out", c->edge->type, "messages received", false, {}, c->type});
      descriptor->type = "dds.reader";
      descriptor->create = [session, raw]() -> std::unique_ptr<Stage> { return std::make_unique<ReaderProxy>(session, raw); };
      proxy.id = "dds_reader[" + c->label + "]";
      proxy.output_types = {c->edge->type};
    }
    descriptor->contract = [contract] { return contract; };
    proxy.type = descriptor->type;
    proxy.descriptor = descriptor.get();
    proxy.contract = contract;
    const std::size_t index = m.stages.size();
    m.stages.push_back(std::move(proxy));
    plan.proxy_descriptors.push_back(std::move(descriptor));
    EdgeModel e = *c->edge;
    if (c->outgoing) {
      e.from_stage = local[c->edge->from_stage];
      e.to_stage = index;
      e.to_port = 0;
      e.feedback = false;  // the loop is closed at the consumer's end, in the other partition
    } else {
      e.from_stage = index;
      e.from_port = 0;
      e.to_stage = local[c->edge->to_stage];
    }
    m.edges.push_back(e);
  }
}

// Waits until every crossing edge has matched its peer (or a session error, an interrupt, the deadline).
void wait_for_peers(const DdsSession& session, const GraphModel& graph, Clock::time_point deadline, const std::function<bool()>& interrupted) {
  for (;;) {
    if (const std::string error = session.first_error(); !error.empty()) {
      // Stay visible a moment, so the peer discovers our endpoints and reports the mismatch too.
      std::this_thread::sleep_for(std::chrono::milliseconds(1500));
      throw std::runtime_error(error);
    }
    std::vector<std::string> waiting;
    for (auto& c : session.edges) {
      std::lock_guard lock(c->mutex);
      // ever_matched, not matched: a fast writer may match, send everything, end its stream and go
      // between two looks here; its samples wait in our history (the proxy drains them).
      if (!c->ever_matched) waiting.push_back("edge '" + c->label + "' (" + (c->outgoing ? "reader" : "writer") + " in partition '" + c->peer_partition + "')");
    }
    if (waiting.empty()) break;
    if (interrupted && interrupted()) throw std::runtime_error("interrupted while waiting for peer partitions");
    if (Clock::now() > deadline) {
      std::string list;
      for (const auto& w : waiting) list += (list.empty() ? "" : "; ") + w;
      char buffer[32];
      std::snprintf(buffer, sizeof buffer, "%g", graph.dds.peer_timeout_s);
      throw std::runtime_error("no peer appeared within " + std::string(buffer) + " s (dds.peer_timeout_s) for: " + list);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// A writer learns of its reader before the reader may have learnt of it, and a best-effort reader
// drops samples from a writer it has not matched yet (a reliable one gets them again from the
// writer's heartbeats): the first best-effort sample waits until the reading partition says that
// all its endpoints have matched.
void wait_for_ready(DdsSession& session, const std::string& partition, Clock::time_point deadline, const std::function<bool()>& interrupted) {
  session.send_control("ready " + partition);
  for (;;) {
    std::vector<std::string> waiting;
    {
      std::lock_guard lock(session.mutex);
      for (auto& c : session.edges) {
        if (c->outgoing && c->edge->best_effort && !session.ready_partitions.count(c->peer_partition)) {
          waiting.push_back("edge '" + c->label + "' (partition '" + c->peer_partition + "' not ready)");
        }
      }
    }
    if (waiting.empty()) break;
    if (interrupted && interrupted()) throw std::runtime_error("interrupted while waiting for peer partitions");
    if (Clock::now() > deadline) {
      std::string list;
      for (const auto& w : waiting) list += (list.empty() ? "" : "; ") + w;
      throw std::runtime_error("no ready signal on the control topic within dds.peer_timeout_s for: " + list);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

}  // namespace

PartitionPlan plan_partition(const GraphModel& graph, const std::string& partition, const std::string& run_id, int domain,
                             const std::function<bool()>& interrupted) {
  check_partition_exists(graph, partition);
  PartitionPlan plan;
  auto session = std::make_shared<DdsSession>();
  session->settings = graph.dds;
  if (domain >= 0) session->settings.domain = domain;
  session->partition = partition;
  plan.session = session;

  const std::string prefix = "sgflow/" + sanitize(graph.name) + "/" + sanitize(run_id) + "/";
  const std::vector<std::size_t> local = split_graph(graph, partition, prefix, plan.model, *session);
  resolve_crossing_types(graph, partition, *session);
  create_participant(graph, *session);
  create_edge_endpoints(*session);
  const bool any_best_effort = std::any_of(session->edges.begin(), session->edges.end(), [](const auto& c) { return c->edge->best_effort; });
  if (any_best_effort) create_control_topic(*session, prefix);
  add_proxies(graph, partition, session, local, plan);

  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(graph.dds.peer_timeout_s));
  wait_for_peers(*session, graph, deadline, interrupted);
  if (any_best_effort) wait_for_ready(*session, partition, deadline, interrupted);
  return plan;
}

}  // namespace sgflow::detail
