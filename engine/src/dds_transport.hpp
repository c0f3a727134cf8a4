// Internal: edges between partitions, carried by Fast DDS.
//
// Running one partition of a graph, every edge that leaves it becomes a `dds.writer` proxy stage fed by
// the producer, and every edge that enters it a `dds.reader` proxy stage (a source) feeding the consumer.
// Each edge is one topic, sgflow/<graph>/<run>/<producer>.<port>-><consumer>.<input>, whose DDS type name
// carries the message type and the hash of its definition, so endpoints built from different schemas
// never match; the participant listener sees such an endpoint and the run is refused naming both hashes.
// A sample is a 40-byte envelope (edge sequence, the sgflow header, an end-of-stream flag) followed by
// the message in Fast CDR. Queue policies map onto QoS: block -> RELIABLE + KEEP_ALL bounded to the
// edge's depth, so a full reader holds the writer back across the process boundary (and TRANSIENT_LOCAL
// with on_peer_lost: wait, so a reader that comes back gets what it may have missed); drop_oldest and
// latest -> RELIABLE + KEEP_LAST(depth + 1, room for the end of stream); a best_effort edge is
// BEST_EFFORT (dds_qos.hpp). Participants use shared memory only unless the graph's `dds:`
// section says otherwise; UDP is whitelisted to the configured interfaces (default 127.0.0.1).
#pragma once

#include "graph_model.hpp"

#include <memory>
#include <string>
#include <vector>

namespace sgflow::detail {

class DdsSession;

struct PartitionPlan {
  GraphModel model;                             // the partition's stages plus proxy stages
  std::vector<std::unique_ptr<StageDescriptor>> proxy_descriptors;
  std::shared_ptr<DdsSession> session;          // outlives every proxy stage instance
};

/// Builds the model of `partition`, creates its DDS endpoints and waits (up to the peer timeout) until
/// every cross-partition edge has matched its peer. Throws std::runtime_error naming the edge and the
/// peer partition when a peer does not appear or was built from another schema.
PartitionPlan plan_partition(const GraphModel& graph, const std::string& partition, const std::string& run_id, int domain,
                             const std::function<bool()>& interrupted);

/// A reader's decoded payloads, kept for reuse: one that no packet shares any more (its only owner is
/// the pool) is decoded into again (TypeInfo::wire_read_into) instead of allocating a new one. Allocating
/// a fresh MiB-sized buffer per message, and filling memory not touched for a while, made some of a
/// 1 MiB ping-pong's decodes take 1-3 ms instead of 30-40 us (the raw Fast DDS peer decodes into one
/// reused sample). Used by one thread at a time (the reader proxy's firing that takes the sample).
struct DdsPayloadPool {
  static constexpr std::size_t kKept = 2;
  std::vector<std::shared_ptr<const void>> kept;
  std::uint64_t fresh = 0;  // payloads allocated because none of the kept ones was free
};

/// One sample of a crossing edge as its reader decodes it.
struct DdsSample {
  std::uint64_t edge_sequence = 0;
  bool end_of_stream = false;
  Packet packet;
  DdsPayloadPool* pool = nullptr;  // the reader's, when it reuses payloads
};

/// Decodes a sample's `size` bytes at `data` (the encapsulation, the envelope, then the message of `type`
/// unless it is the end of stream) into `out`, into a payload of `out.pool` that nothing shares when
/// there is one. Throws std::exception (Fast CDR's exceptions) for a sample
/// cut short, a length longer than the sample, a bad end-of-stream flag or trailing bytes: the reader
/// counts such a sample as corrupt and drops it.
void decode_dds_sample(const TypeInfo& type, char* data, std::size_t size, DdsSample& out);

/// Errors the DDS side saw during the run (peer lost, corrupt samples, gaps), empty when none.
std::string dds_session_error(const DdsSession& session);

/// Every locator the session's participant announces, as "SHM:..." / "UDPv4:a.b.c.d:port" (tests).
std::vector<std::string> dds_session_locators(const DdsSession& session);

}  // namespace sgflow::detail
