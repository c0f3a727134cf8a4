// The generated message types against fastddsgen's code for the same IDL: identical bytes on the wire,
// identical serialized sizes, and definition hashes that change when a definition changes.
#include <sgflow/messages.hpp>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <gtest/gtest.h>

#include "perception.h"

namespace {

sgflow::msg::RgbdFrame sample_frame() {
  sgflow::msg::RgbdFrame f;
  f.stamp_ns = 123456789012345ull;
  f.view = 7;
  f.intrinsics = {4, 3, 525.0, 526.5, 319.5, 239.5};
  f.camera_in_base.parent = "base";
  f.camera_in_base.child = "camera";
  f.camera_in_base.position = {0.1, -0.2, 0.9};
  f.camera_in_base.orientation = {0.7071, 0.0, 0.7071, 0.0};
  f.rgb.assign(4 * 3 * 3, 0);
  for (std::size_t i = 0; i < f.rgb.size(); ++i) f.rgb[i] = static_cast<std::uint8_t>(i * 7);
  f.depth.assign(12, 0.0f);
  for (std::size_t i = 0; i < f.depth.size(); ++i) f.depth[i] = 0.5f + static_cast<float>(i) * 0.01f;
  f.instance_mask.assign(12, 0);
  f.instance_mask[5] = 2;
  f.instance_names = {"background", "kiwi_1", "microwave_1"};
  return f;
}

template <class Write>
std::vector<char> bytes_of(Write write) {
  std::vector<char> buffer(1 << 16);
  eprosima::fastcdr::FastBuffer fb(buffer.data(), buffer.size());
  eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
  write(cdr);
  buffer.resize(cdr.getSerializedDataLength());
  return buffer;
}

}  // namespace

TEST(WireFormat, SgflowBytesDecodeWithFastddsgenCodeAndBack) {
  const auto ours = sample_frame();
  auto bytes = bytes_of([&](eprosima::fastcdr::Cdr& cdr) { sgflow::msg::cdr_write(cdr, ours); });
  EXPECT_EQ(bytes.size(), sgflow::msg::cdr_size(ours));

  fastddsgen_ref::msg::RgbdFrame theirs;
  {
    eprosima::fastcdr::FastBuffer fb(bytes.data(), bytes.size());
    eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
    theirs.deserialize(cdr);
  }
  EXPECT_EQ(theirs.stamp_ns(), ours.stamp_ns);
  EXPECT_EQ(theirs.view(), ours.view);
  EXPECT_EQ(theirs.intrinsics().fx(), 525.0);
  EXPECT_EQ(theirs.camera_in_base().child(), "camera");
  EXPECT_EQ(theirs.camera_in_base().orientation().z(), 0.0);
  EXPECT_EQ(theirs.rgb(), ours.rgb);
  EXPECT_EQ(theirs.depth(), ours.depth);
  EXPECT_EQ(theirs.instance_mask(), ours.instance_mask);
  EXPECT_EQ(theirs.instance_names(), ours.instance_names);
  EXPECT_EQ(fastddsgen_ref::msg::RgbdFrame::getCdrSerializedSize(theirs), bytes.size());

  // And fastddsgen's bytes decode into the generated struct, byte for byte the same.
  auto back = bytes_of([&](eprosima::fastcdr::Cdr& cdr) { theirs.serialize(cdr); });
  EXPECT_EQ(back, bytes);
  sgflow::msg::RgbdFrame again;
  eprosima::fastcdr::FastBuffer fb(back.data(), back.size());
  eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
  sgflow::msg::cdr_read(cdr, again);
  EXPECT_EQ(again.instance_names, ours.instance_names);
  EXPECT_EQ(again.depth, ours.depth);
}

TEST(WireFormat, SizesMatchFastddsgenAtEveryAlignment) {
  // A nested sequence of structs with doubles after a string: alignment padding depends on offsets.
  sgflow::msg::Detections ours;
  ours.stamp_ns = 1;
  ours.view = 2;
  for (int i = 0; i < 3; ++i) {
    sgflow::msg::Detection d;
    d.class_name = std::string(static_cast<std::size_t>(i + 1), 'x');
    d.score = 0.5 + i;
    d.box = {1, 2, 3, 4};
    d.has_position = i % 2 == 1;
    ours.detections.push_back(d);
  }
  auto bytes = bytes_of([&](eprosima::fastcdr::Cdr& cdr) { sgflow::msg::cdr_write(cdr, ours); });
  fastddsgen_ref::msg::Detections theirs;
  eprosima::fastcdr::FastBuffer fb(bytes.data(), bytes.size());
  eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
  theirs.deserialize(cdr);
  ASSERT_EQ(theirs.detections().size(), 3u);
  EXPECT_EQ(theirs.detections()[2].class_name(), "xxx");
  EXPECT_EQ(theirs.detections()[1].has_position(), true);
  EXPECT_EQ(sgflow::msg::cdr_size(ours), bytes.size());
  EXPECT_EQ(fastddsgen_ref::msg::Detections::getCdrSerializedSize(theirs), bytes.size());
}

TEST(WireFormat, EveryTypeHasANameAndADistinctHash) {
  std::set<std::uint64_t> hashes{sgflow::MessageTraits<sgflow::msg::Int>::hash, sgflow::MessageTraits<sgflow::msg::Real>::hash,
                                 sgflow::MessageTraits<sgflow::msg::Text>::hash, sgflow::MessageTraits<sgflow::msg::Blob>::hash,
                                 sgflow::MessageTraits<sgflow::msg::RgbdFrame>::hash, sgflow::MessageTraits<sgflow::msg::Tracks>::hash,
                                 sgflow::MessageTraits<sgflow::msg::UnifiedSceneGraph>::hash,
                                 sgflow::MessageTraits<sgflow::msg::TaskPlan>::hash, sgflow::MessageTraits<sgflow::msg::PoseGraph>::hash};
  EXPECT_EQ(hashes.size(), 9u);
  EXPECT_EQ(sgflow::MessageTraits<sgflow::msg::RgbdFrame>::name, "sgflow.msg.RgbdFrame");
  EXPECT_EQ(sgflow::type_info<sgflow::msg::RgbdFrame>().hash, sgflow::MessageTraits<sgflow::msg::RgbdFrame>::hash);
  EXPECT_NE(sgflow::type_info<sgflow::msg::RgbdFrame>().wire_write, nullptr);
}

TEST(WireFormat, JsonSummarisesLargeArrays) {
  std::string json;
  auto frame = sample_frame();
  frame.rgb.resize(640 * 480 * 3);
  sgflow::msg::write_json(frame, json);
  EXPECT_NE(json.find("\"rgb\":{\"size\":921600}"), std::string::npos) << json;
  EXPECT_NE(json.find("\"depth\":[0.5,0.51,0.52,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"instance_names\":[\"background\",\"kiwi_1\",\"microwave_1\"]"), std::string::npos) << json;
  EXPECT_NE(json.find("\"fx\":525"), std::string::npos) << json;
}
