// Internal: the QoS of an edge's DDS endpoints, from its queue policy and depth (dds_transport.cpp).
// The raw Fast DDS baseline of `sgflow bench` builds its endpoints with these too, so that the two sides
// of every DDS figure cannot drift apart: an earlier baseline left the writer at Fast DDS's default
// durability (TRANSIENT_LOCAL) beside sgflow's VOLATILE, which changed when its payload pool grew.
#pragma once

#include "graph_model.hpp"

#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

namespace sgflow::detail {

/// block -> RELIABLE, KEEP_ALL of depth + 1 samples (twice that and TRANSIENT_LOCAL with
/// `keep_for_lost_peer`, else VOLATILE); drop_oldest and latest -> KEEP_LAST; best_effort edges
/// BEST_EFFORT. Heartbeat every 20 ms, no NACK response delay, no data sharing.
eprosima::fastdds::dds::DataWriterQos edge_writer_qos(const EdgeModel& edge, bool keep_for_lost_peer);
eprosima::fastdds::dds::DataReaderQos edge_reader_qos(const EdgeModel& edge, bool keep_for_lost_peer);

}  // namespace sgflow::detail
