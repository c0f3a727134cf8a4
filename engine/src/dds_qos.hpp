// Internal: the QoS of a partition's DDS participant and of an edge's endpoints (dds_transport.cpp).
// The raw Fast DDS baseline of `sgflow bench` builds its participant and endpoints with these too, so that the two sides
// of every DDS figure cannot drift apart: an earlier baseline left the writer at Fast DDS's default
// durability (TRANSIENT_LOCAL) beside sgflow's VOLATILE, which changed when its payload pool grew.
#pragma once

#include "graph_model.hpp"

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include <cstdint>
#include <string>

namespace sgflow::detail {

/// Shared-memory sizes of a participant: its segment and the largest message its transport carries.
struct ShmSizes {
  std::uint64_t segment = 0;
  std::uint64_t max_message = 0;
};

/// The transports `d` names (shared memory sized by `sizes`; UDP whitelisted to d.interfaces), and a
/// 2 s lease announced every 0.5 s, so that a peer that dies is noticed within about two seconds.
eprosima::fastdds::dds::DomainParticipantQos participant_qos(const DdsSettings& d, const std::string& name, const ShmSizes& sizes);

/// block -> RELIABLE, KEEP_ALL of depth + 1 samples (twice that and TRANSIENT_LOCAL with
/// `keep_for_lost_peer`, else VOLATILE); drop_oldest and latest -> KEEP_LAST; best_effort edges
/// BEST_EFFORT. Heartbeat every 20 ms, no NACK response delay, no data sharing.
eprosima::fastdds::dds::DataWriterQos edge_writer_qos(const EdgeModel& edge, bool keep_for_lost_peer);
eprosima::fastdds::dds::DataReaderQos edge_reader_qos(const EdgeModel& edge, bool keep_for_lost_peer);

}  // namespace sgflow::detail
