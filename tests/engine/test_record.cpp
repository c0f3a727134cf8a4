// Recording (issue 19 items 1 and 4): sgflow run --record writes MCAP; the reader, `sgflow record info`
// and `sgflow record cat` read it back; cut, corrupt and foreign files are clear errors or, when a
// writer was killed, readable up to the last complete chunk.
#include "test_support.hpp"

#include "mcap.hpp"
#include "recorder.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <fstream>
#include <sstream>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace sgflow;
using sgflow::test::Collector;

namespace {

const std::filesystem::path kTmp = sgflow::test::temp_dir("record");

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void spit(const std::filesystem::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

struct Cli {
  int code = -1;
  std::string out, err;
};

Cli sgflow_cli(const std::string& args) {
  static int n = 0;
  const auto out = kTmp / ("out" + std::to_string(++n));
  const auto err = kTmp / ("err" + std::to_string(n));
  const std::string command = "cd '" + kTmp.string() + "' && '" SGFLOW_BINARY "' " + args + " >'" + out.string() + "' 2>'" + err.string() + "' </dev/null";
  const int status = std::system(command.c_str());
  return Cli{WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
}

constexpr const char* kGraph = R"(
name: record_test
stages:
  n: {type: core.counter, params: {count: 300, episode: 4}}
  x: {type: core.affine, params: {scale: 3, offset: 1}, inputs: {in: n.out}}
  c: {type: test.collect, params: {key: rec}, inputs: {in: x.out}}
)";

struct ReadBack {
  detail::McapScan scan;
  std::map<std::string, std::vector<detail::RecordedMessage>> by_topic;
  std::map<std::string, std::vector<std::pair<std::uint64_t, std::uint32_t>>> times;  // log time, sequence
};

ReadBack read_back(const std::filesystem::path& path) {
  ReadBack r;
  r.scan = detail::scan_mcap(path.string(), detail::check_recorded_channel, [&](const detail::McapMessageView& m) {
    r.by_topic[m.channel->topic].push_back(detail::decode_recorded(m, type_info<msg::Int>()));
    r.times[m.channel->topic].emplace_back(m.log_time, m.sequence);
    return true;
  });
  return r;
}

// Top-level records of a file: (offset, opcode, total length).
std::vector<std::tuple<std::size_t, int, std::size_t>> top_records(const std::string& bytes) {
  std::vector<std::tuple<std::size_t, int, std::size_t>> out;
  std::size_t at = 8;
  while (at + 9 <= bytes.size()) {
    std::uint64_t len = 0;
    std::memcpy(&len, bytes.data() + at + 1, 8);
    out.emplace_back(at, static_cast<unsigned char>(bytes[at]), 9 + len);
    at += 9 + len;
  }
  return out;
}

class Record : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override { Collector::instance().clear(); }
};

}  // namespace

TEST_P(Record, RoundTripKeepsEveryHeaderAndValue) {
  const auto path = kTmp / ("round_" + GetParam() + ".mcap");
  auto p = Pipeline::from_string(kGraph, "<test>", test::test_registry());
  RunOptions o = test::options_with(3);
  o.record_path = path.string();
  o.record_compression = GetParam();
  o.record_chunk_bytes = 2000;  // several chunks
  o.run_id = "r42";
  const RunResult r = p->run(o);
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(r.record_messages, 600u);
  EXPECT_EQ(r.record_dropped, 0u);
  EXPECT_NE(r.format_table().find("recorded 600 messages"), std::string::npos) << r.format_table();

  const ReadBack b = read_back(path);
  EXPECT_TRUE(b.scan.summary);
  EXPECT_TRUE(b.scan.statistics);
  EXPECT_EQ(b.scan.statistics_messages, 600u);
  EXPECT_GT(b.scan.chunks, 2u);
  EXPECT_EQ(b.scan.compressions.count(GetParam() == "none" ? "" : GetParam()), 1u);
  EXPECT_EQ(b.scan.library, "sgflow " SGFLOW_VERSION_STRING);
  ASSERT_EQ(b.scan.channels.size(), 2u);
  for (const auto& [id, ch] : b.scan.channels) {
    EXPECT_EQ(ch.message_encoding, "cdr");
    EXPECT_EQ(ch.metadata.at("sgflow.type"), "sgflow.msg.Int");
    EXPECT_EQ(ch.metadata.at("sgflow.idl_hash"), detail::hex64(type_info<msg::Int>().hash));
    EXPECT_EQ(ch.metadata.at("sgflow.graph"), "record_test");
    EXPECT_EQ(ch.metadata.at("sgflow.run_id"), "r42");
    const auto& schema = b.scan.schemas.at(ch.schema_id);
    EXPECT_EQ(schema.encoding, "omgidl");
    EXPECT_EQ(schema.name, "sgflow::edge::msg_Int");
    EXPECT_NE(schema.data.find("struct Int { long long value; };"), std::string::npos);
    EXPECT_EQ(schema.data.find("#include"), std::string::npos);
    EXPECT_NE(schema.data.find("struct msg_Int {"), std::string::npos);
    EXPECT_EQ(schema.data.find(" sequence;"), std::string::npos) << "sequence is an IDL keyword, not a field name";
  }
  // Every message the collector saw, header and value, is the recorded x.out.
  const auto seen = Collector::instance().get("rec");
  const auto& recorded = b.by_topic.at("x.out");
  ASSERT_EQ(recorded.size(), seen.size());
  ASSERT_EQ(seen.size(), 300u);
  for (std::size_t i = 0; i < seen.size(); ++i) {
    const auto& got = recorded[i].packet;
    EXPECT_EQ(got.header.sequence, seen[i].header.sequence);
    EXPECT_EQ(got.header.stamp_ns, seen[i].header.stamp_ns);
    EXPECT_EQ(got.header.episode, seen[i].header.episode);
    EXPECT_EQ(got.header.origin, seen[i].header.origin);
    EXPECT_EQ(got.as<msg::Int>()->value, seen[i].as<msg::Int>()->value);
    EXPECT_EQ(recorded[i].edge_sequence, i);
    EXPECT_EQ(b.times.at("x.out")[i].first, static_cast<std::uint64_t>(seen[i].header.stamp_ns));
    EXPECT_EQ(b.times.at("x.out")[i].second, static_cast<std::uint32_t>(seen[i].header.sequence));
  }
  const auto& counted = b.by_topic.at("n.out");
  ASSERT_EQ(counted.size(), 300u);
  for (std::size_t i = 0; i < counted.size(); ++i) {
    EXPECT_EQ(counted[i].packet.as<msg::Int>()->value, static_cast<std::int64_t>(i));
    EXPECT_EQ(counted[i].packet.header.episode, 4u);
  }

  // The same through the command line.
  const Cli info = sgflow_cli("record info '" + path.string() + "'");
  EXPECT_EQ(info.code, 0) << info.err;
  EXPECT_NE(info.out.find("x.out"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("sgflow.msg.Int"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("600 messages on 2 channels"), std::string::npos) << info.out;
  EXPECT_EQ(info.out.find("summary missing"), std::string::npos) << info.out;
  const Cli cat = sgflow_cli("record cat '" + path.string() + "' --channel x.out --limit 3");
  ASSERT_EQ(cat.code, 0) << cat.err;
  std::istringstream lines(cat.out);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j["sequence"].get<std::uint64_t>(), static_cast<std::uint64_t>(n));
    EXPECT_EQ(j["message"]["value"].get<std::int64_t>(), 3 * n + 1);
    EXPECT_EQ(j["header"]["episode"].get<std::uint64_t>(), 4u);
    EXPECT_EQ(j["log_time"].get<std::uint64_t>(), static_cast<std::uint64_t>(seen[static_cast<std::size_t>(n)].header.stamp_ns));
    ++n;
  }
  EXPECT_EQ(n, 3);
  const Cli missing = sgflow_cli("record cat '" + path.string() + "' --channel nope.out");
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find("no channel 'nope.out'"), std::string::npos) << missing.err;
}

INSTANTIATE_TEST_SUITE_P(Compression, Record, ::testing::Values("zstd", "lz4", "none"));

// A chunk compressed by another lz4 implementation than sgflow's writer: the records of an
// uncompressed recording's chunk through the lz4 command-line tool (its default frame: no content size,
// a content checksum), in a file closed without a summary. Then a corrupt and a cut frame.
TEST(RecordFiles, ReadsLz4ChunksMadeByTheLz4Tool) {
  if (std::system("lz4 --version >/dev/null 2>&1") != 0) GTEST_SKIP() << "no lz4 command (Debian package lz4, see .ci/setup)";
  Collector::instance().clear();
  const auto plain_path = kTmp / "lz4_source.mcap";
  auto p = Pipeline::from_string(kGraph, "<test>", test::test_registry());
  RunOptions o = test::options_with(2);
  o.record_path = plain_path.string();
  o.record_compression = "none";
  o.record_chunk_bytes = 1 << 24;  // one chunk
  ASSERT_EQ(p->run(o).outcome, RunResult::Outcome::kCompleted);
  const std::string bytes = slurp(plain_path);
  std::size_t chunk_at = 0, data_end_at = 0;
  for (const auto& [at, op, length] : top_records(bytes)) {
    if (op == 0x06) chunk_at = at;
    if (op == 0x0F) data_end_at = at;
  }
  ASSERT_GT(chunk_at, 0u);
  ASSERT_GT(data_end_at, chunk_at);
  auto le64 = [&](std::size_t at) {
    std::uint64_t v = 0;
    std::memcpy(&v, bytes.data() + at, 8);
    return v;
  };
  auto put = [](std::string& out, std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
  };
  // Chunk: start, end, uncompressed_size, crc, compression (u32 length + text), records (u64 length + bytes).
  const std::size_t body = chunk_at + 9;
  ASSERT_EQ(bytes.substr(body + 28, 4), std::string(4, '\0')) << "compression '' (none)";
  const std::uint64_t records_size = le64(body + 32);
  ASSERT_EQ(records_size, le64(body + 16));
  spit(kTmp / "lz4_records.bin", std::string_view(bytes).substr(body + 40, records_size));
  ASSERT_EQ(std::system(("lz4 -q -f -c '" + (kTmp / "lz4_records.bin").string() + "' > '" + (kTmp / "lz4_records.lz4").string() + "'").c_str()), 0);
  const std::string frame = slurp(kTmp / "lz4_records.lz4");
  ASSERT_EQ(frame.substr(0, 4), std::string("\x04\x22\x4d\x18", 4)) << "the LZ4 frame magic";
  auto file_with = [&](const std::string& records) {
    std::string chunk = bytes.substr(body, 28);  // start, end, uncompressed_size, crc: unchanged
    put(chunk, 3, 4);
    chunk += "lz4";
    put(chunk, records.size(), 8);
    chunk += records;
    std::string out = bytes.substr(0, chunk_at);
    out += static_cast<char>(0x06);
    put(out, chunk.size(), 8);
    out += chunk;
    out += bytes.substr(chunk_at + 9 + le64(chunk_at + 1), data_end_at - (chunk_at + 9 + le64(chunk_at + 1)));  // its message indexes
    out += std::string("\x0f\x04\0\0\0\0\0\0\0", 9) + std::string(4, '\0');                                  // DataEnd, no CRC
    out += std::string("\x02\x14\0\0\0\0\0\0\0", 9) + std::string(20, '\0');                                 // Footer: no summary
    out += std::string("\x89MCAP0\r\n", 8);
    return out;
  };
  spit(kTmp / "lz4_tool.mcap", file_with(frame));
  const ReadBack plain = read_back(plain_path);
  const ReadBack lz4 = read_back(kTmp / "lz4_tool.mcap");
  EXPECT_EQ(lz4.scan.compressions.count("lz4"), 1u);
  EXPECT_EQ(lz4.scan.chunks, 1u);
  ASSERT_EQ(lz4.by_topic.size(), 2u);
  for (const auto& [topic, messages] : plain.by_topic) {
    const auto& got = lz4.by_topic.at(topic);
    ASSERT_EQ(got.size(), messages.size()) << topic;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].packet.header.sequence, messages[i].packet.header.sequence);
      EXPECT_EQ(got[i].packet.header.stamp_ns, messages[i].packet.header.stamp_ns);
      EXPECT_EQ(got[i].packet.as<msg::Int>()->value, messages[i].packet.as<msg::Int>()->value);
    }
  }
  Cli c = sgflow_cli("record info lz4_tool.mcap");
  EXPECT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("chunks: 1 (lz4 1)"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("600 messages on 2 channels"), std::string::npos) << c.out;
  // A flipped byte inside the frame, and the frame cut short: errors naming the chunk, exit 1. Not every
  // flip changes what a frame decodes to (a match offset moved by 64 bytes can point at the same bytes of
  // these repetitive records: seen once in CI), so the flip is the first one from the middle on that
  // the lz4 tool itself finds corrupt.
  std::string corrupt;
  for (std::size_t at = frame.size() / 2; at + 8 < frame.size() && corrupt.empty(); ++at) {
    std::string flipped = frame;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x40);
    spit(kTmp / "lz4_flipped.lz4", flipped);
    if (std::system(("lz4 -q -t '" + (kTmp / "lz4_flipped.lz4").string() + "' 2> /dev/null").c_str()) != 0) corrupt = flipped;
  }
  ASSERT_FALSE(corrupt.empty()) << "no flipped byte made the frame corrupt for the lz4 tool";
  spit(kTmp / "lz4_corrupt.mcap", file_with(corrupt));
  spit(kTmp / "lz4_cut.mcap", file_with(frame.substr(0, frame.size() - 12)));
  for (const std::string name : {"lz4_corrupt.mcap", "lz4_cut.mcap"}) {
    c = sgflow_cli("record info " + name);
    EXPECT_EQ(c.code, 1) << name << ": " << c.out << c.err;
    EXPECT_NE(c.err.find("the chunk at byte " + std::to_string(chunk_at)), std::string::npos) << name << ": " << c.err;
  }
}

TEST(RecordPolicy, BlockLosesNothingEvenWithATinyQueue) {
  Collector::instance().clear();
  const auto path = kTmp / "block.mcap";
  auto p = Pipeline::from_string(kGraph, "<test>", test::test_registry());
  RunOptions o = test::options_with(2);
  o.record_path = path.string();
  o.record_queue = 1;
  o.record_chunk_bytes = 64;  // a write(2) per message: a slow writer
  const RunResult r = p->run(o);
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(r.record_dropped, 0u);
  EXPECT_EQ(r.record_messages, r.stage("n")->messages_out + r.stage("x")->messages_out);
  EXPECT_EQ(read_back(path).by_topic.at("x.out").size(), 300u);
}

TEST(RecordPolicy, DropCountsWhatItDidNotRecord) {
  Collector::instance().clear();
  const auto path = kTmp / "drop.mcap";
  auto p = Pipeline::from_string(R"(
stages:
  n: {type: core.counter, params: {count: 20000}}
  c: {type: test.collect, params: {key: drop}, inputs: {in: n.out}}
)",
                                 "<test>", test::test_registry());
  RunOptions o = test::options_with(2);
  o.record_path = path.string();
  o.record_policy = "drop";
  o.record_queue = 1;
  o.record_chunk_bytes = 64;
  const RunResult r = p->run(o);
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().get("drop").size(), 20000u);  // the graph itself loses nothing
  EXPECT_GT(r.record_dropped, 0u);
  EXPECT_EQ(r.record_messages + r.record_dropped, r.stage("n")->messages_out);
  EXPECT_EQ(read_back(path).by_topic.at("n.out").size(), r.record_messages);
  EXPECT_NE(r.format_table().find("not recorded (--record-policy drop)"), std::string::npos) << r.format_table();
}

TEST(RecordEdges, NamedPortsOnlyAndBadNamesAreClearErrors) {
  Collector::instance().clear();
  const auto path = kTmp / "named.mcap";
  auto p = Pipeline::from_string(kGraph, "<test>", test::test_registry());
  RunOptions o = test::options_with(2);
  o.record_path = path.string();
  o.record_edges = {"x.out"};
  RunResult r = p->run(o);
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  const ReadBack b = read_back(path);
  ASSERT_EQ(b.by_topic.size(), 1u);
  EXPECT_EQ(b.by_topic.begin()->first, "x.out");
  o.record_edges = {"x.nope"};
  r = p->run(o);
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("stage 'x' has no output 'nope'"), std::string::npos) << r.error;
  o.record_edges = {"y.out"};
  r = p->run(o);
  EXPECT_NE(r.error.find("'y.out' names no stage"), std::string::npos) << r.error;
}

TEST(RecordFiles, TheChunkCrcIsTheIeeeCrc32OfMcap) {
  // The CRC-32 MCAP specifies (reflected IEEE, as zlib and gzip): its check value, and a bitwise
  // reference over random bytes of many lengths and alignments, whole and in two pieces.
  EXPECT_EQ(detail::crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(detail::crc32("", 0), 0u);
  auto reference = [](const unsigned char* p, std::size_t n, std::uint32_t crc) {
    crc = ~crc;
    for (std::size_t i = 0; i < n; ++i) {
      crc ^= p[i];
      for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
  };
  std::vector<unsigned char> bytes(70000);
  std::uint64_t x = 88172645463325252ull;
  for (auto& b : bytes) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    b = static_cast<unsigned char>(x);
  }
  for (std::size_t n : {1u, 3u, 15u, 16u, 17u, 63u, 64u, 65u, 255u, 256u, 1000u, 4097u, 69990u}) {
    for (std::size_t offset : {0u, 1u, 7u}) {
      const unsigned char* p = bytes.data() + offset;
      const std::uint32_t whole = detail::crc32(p, n);
      EXPECT_EQ(whole, reference(p, n, 0)) << n << " bytes at offset " << offset;
      const std::size_t cut = n / 3;
      EXPECT_EQ(detail::crc32(p + cut, n - cut, detail::crc32(p, cut)), whole) << "in two pieces: " << n;
    }
  }
}

TEST(RecordSection, TheGraphFileRecordsItsRunsAndTheCommandLineOverridesItKeyByKey) {
  Collector::instance().clear();
  const auto path = kTmp / "section.mcap";
  std::filesystem::remove(path);
  const std::string graph = std::string(kGraph) + "record: {path: '" + path.string() + "', edges: [x.out], compression: lz4, queue: 8, chunk_bytes: 512}\n";
  auto p = Pipeline::from_string(graph, "<test>", test::test_registry());
  RunResult r = p->run(test::options_with(2));
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(r.record_path, path.string());
  EXPECT_EQ(r.record_messages, 300u);
  ReadBack b = read_back(path);
  ASSERT_EQ(b.by_topic.size(), 1u) << "only the edges the section lists";
  EXPECT_EQ(b.by_topic.begin()->first, "x.out");
  ASSERT_EQ(b.scan.compressions.size(), 1u);
  EXPECT_EQ(b.scan.compressions.begin()->first, "lz4");
  EXPECT_GT(b.scan.chunks, 20u) << "512-byte chunks";
  // record_from_graph = false (--no-record): no file.
  std::filesystem::remove(path);
  RunOptions off = test::options_with(2);
  off.record_from_graph = false;
  r = p->run(off);
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_TRUE(r.record_path.empty());
  EXPECT_FALSE(std::filesystem::exists(path));
  // A path given to run() replaces the whole section (the CLI merges key by key, below).
  const auto other = kTmp / "section_other.mcap";
  RunOptions given = test::options_with(2);
  given.record_path = other.string();
  r = p->run(given);
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_EQ(read_back(other).by_topic.size(), 2u) << "every consumed edge: the section's edges were not applied";
  // apply_record_section fills the options from the file.
  RunOptions filled;
  ASSERT_TRUE(p->apply_record_section(filled));
  EXPECT_EQ(filled.record_path, path.string());
  EXPECT_EQ(filled.record_edges, std::vector<std::string>{"x.out"});
  EXPECT_EQ(filled.record_compression, "lz4");
  EXPECT_EQ(filled.record_policy, "block");
  EXPECT_EQ(filled.record_queue, 8u);
  EXPECT_EQ(filled.record_chunk_bytes, 512u);
  RunOptions none;
  EXPECT_FALSE(Pipeline::from_string(kGraph, "<test>", test::test_registry())->apply_record_section(none));

  // The command line: --record-compression overrides that key alone; --no-record turns it off.
  std::ofstream(kTmp / "section.yaml") << "plugins: [sgflow_core]\nstages:\n  n: {type: core.counter, params: {count: 50}}\n"
                                          "  x: {type: core.affine, params: {scale: 3}, inputs: {in: n.out}}\n"
                                          "  s: {type: core.jsonl_writer, params: {path: section_out.jsonl}, inputs: {in: x.out}}\n"
                                          "record: {path: section_cli.mcap, edges: [n.out], compression: lz4}\n";
  const auto cli_file = kTmp / "section_cli.mcap";
  std::filesystem::remove(cli_file);
  Cli c = sgflow_cli("run section.yaml --quiet --no-stats --record-compression none");
  ASSERT_EQ(c.code, 0) << c.err;
  b = read_back(cli_file);
  ASSERT_EQ(b.by_topic.size(), 1u);
  EXPECT_EQ(b.by_topic.begin()->first, "n.out") << "the section's edges";
  EXPECT_EQ(b.scan.compressions.begin()->first, "") << "the command line's compression (none)";
  c = sgflow_cli("run section.yaml --quiet --no-stats --record section_flag.mcap");
  ASSERT_EQ(c.code, 0) << c.err;
  b = read_back(kTmp / "section_flag.mcap");
  ASSERT_EQ(b.by_topic.size(), 1u);
  EXPECT_EQ(b.scan.compressions.begin()->first, "lz4") << "the section's compression, the command line's path";
  std::filesystem::remove(cli_file);
  c = sgflow_cli("run section.yaml --quiet --no-stats --no-record");
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_FALSE(std::filesystem::exists(cli_file));
  c = sgflow_cli("run section.yaml --no-record --record x.mcap");
  EXPECT_EQ(c.code, 2) << "--no-record excludes --record";
  // Replaying a recording into the graph that made it: the section would overwrite the file replayed.
  c = sgflow_cli("run section.yaml --quiet --record section_cli.mcap");
  ASSERT_EQ(c.code, 0) << c.err;
  c = sgflow_cli("run section.yaml --quiet --replay section_cli.mcap --from x");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("would overwrite the file being replayed"), std::string::npos) << c.err;
  EXPECT_EQ(read_back(cli_file).by_topic.at("n.out").size(), 50u) << "the recording is intact";
  c = sgflow_cli("run section.yaml --quiet --no-stats --replay section_cli.mcap --from x --no-record");
  EXPECT_EQ(c.code, 0) << c.err;
}

TEST(RecordSection, NeverRecordsOverTheFileACoreReplayStageReads) {
  // A graph whose core.replay stage reads X and records to X (by the section, or by another name of
  // the same file): refused before the recorder truncates X.
  std::ofstream(kTmp / "self.yaml") << "plugins: [sgflow_core]\nstages:\n  n: {type: core.counter, params: {count: 5}}\n"
                                       "  s: {type: core.jsonl_writer, params: {path: self_out.jsonl}, inputs: {in: n.out}}\n";
  Cli c = sgflow_cli("run self.yaml --quiet --no-stats --record self.mcap");
  ASSERT_EQ(c.code, 0) << c.err;
  const std::string before = slurp(kTmp / "self.mcap");
  std::filesystem::remove(kTmp / "self_link.mcap");
  std::filesystem::create_hard_link(kTmp / "self.mcap", kTmp / "self_link.mcap");
  std::ofstream(kTmp / "self_replay.yaml") << "stages:\n  r: {type: core.replay, params: {path: self.mcap, channels: [v=n.out], rate: max}}\n"
                                              "  s: {type: core.jsonl_writer, params: {path: self_replayed.jsonl}, inputs: {in: r.v}}\n"
                                              "record: {path: self.mcap}\n";
  for (const std::string args : {"run self_replay.yaml --quiet", "run self_replay.yaml --quiet --record self_link.mcap",
                                 "run self_replay.yaml --quiet --record ./sub/../self.mcap"}) {
    std::filesystem::create_directories(kTmp / "sub");
    c = sgflow_cli(args);
    EXPECT_EQ(c.code, 1) << args;
    EXPECT_NE(c.err.find("would overwrite the file being replayed by stage 'r' (core.replay)"), std::string::npos) << args << ": " << c.err;
    EXPECT_EQ(slurp(kTmp / "self.mcap"), before) << args << ": the recording was touched";
  }
  c = sgflow_cli("run self_replay.yaml --quiet --no-stats --record self_again.mcap");
  EXPECT_EQ(c.code, 0) << c.err;
}

TEST(RecordFiles, AMessageTakenBackLeavesAFileThatReadsWhole) {
  const auto path = kTmp / "taken_back.mcap";
  detail::McapWriter w;
  w.open(path.string(), "sgflow", "test", detail::McapWriter::Compression::kNone, 256);
  const auto ch = w.add_channel(w.add_schema("sgflow::edge::msg_Int", "omgidl", "struct X {};"), "n.out", "cdr",
                                {{"sgflow.type", "sgflow.msg.Int"}, {"sgflow.idl_hash", detail::hex64(type_info<msg::Int>().hash)}});
  for (std::int64_t i = 0; i < 20; ++i) {
    Header h;
    h.sequence = static_cast<std::uint64_t>(i);
    h.stamp_ns = 1000 + i;
    const Packet p = make_packet(msg::Int{i}, h);
    if (i % 3 == 1) {  // a serializer that failed half-way: taken back
      char* at = w.begin_message(ch, static_cast<std::uint32_t>(i), 1000, 1000, 64);
      std::memset(at, 0x5A, 10);
      w.abort_message();
      continue;
    }
    detail::write_recorded(w, ch, p, static_cast<std::uint64_t>(i));
  }
  w.close();
  const ReadBack b = read_back(path);
  ASSERT_TRUE(b.scan.summary);
  const auto& got = b.by_topic.at("n.out");
  ASSERT_EQ(got.size(), 13u);
  std::size_t k = 0;
  for (std::int64_t i = 0; i < 20; ++i) {
    if (i % 3 == 1) continue;
    EXPECT_EQ(got[k].packet.as<msg::Int>()->value, i);
    EXPECT_EQ(got[k++].packet.header.stamp_ns, 1000 + i);
  }
  EXPECT_EQ(b.scan.statistics_messages, 13u);
}

TEST(RecordFiles, AFailedWriteLeavesNoSummaryWithWrongOffsets) {
  // /dev/full refuses every write (ENOSPC): the writer says so, and close() writes no summary.
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  detail::McapWriter w;
  try {
    w.open("/dev/full", "sgflow", "test", detail::McapWriter::Compression::kNone, 64);
    FAIL() << "the header's write to /dev/full did not fail";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write /dev/full"), std::string::npos) << e.what();
  }
  try {
    w.close();
    FAIL() << "close() after a failed write succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("without a summary"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(w.is_open());
}

TEST(RecordSection, MistakesAreReportedWithTheirLine) {
  auto errors = [](const std::string& section) {
    try {
      Pipeline::from_string(std::string(kGraph) + section, "g.yaml", test::test_registry());
    } catch (const ValidationError& e) {
      return std::string(e.what());
    }
    return std::string("(loaded)");
  };
  EXPECT_NE(errors("record: {path: a.mcap, compresion: lz4}\n").find("g.yaml:7:24: record: unknown key 'compresion'; did you mean 'compression'?"),
            std::string::npos)
      << errors("record: {path: a.mcap, compresion: lz4}\n");
  EXPECT_NE(errors("record: {path: a.mcap, edges: [x.outt]}\n").find("g.yaml:7:32: record: edge 'x.outt': stage 'x' (core.affine) has no output 'outt'; did you mean 'out'? (its outputs: out)"),
            std::string::npos)
      << errors("record: {path: a.mcap, edges: [x.outt]}\n");
  EXPECT_NE(errors("record: {path: a.mcap, edges: [y.out]}\n").find("record: edge 'y.out': unknown stage 'y'"), std::string::npos);
  EXPECT_NE(errors("record: {edges: [x.out]}\n").find("record: 'path' (the MCAP file to write) is required"), std::string::npos);
  EXPECT_NE(errors("record: {path: a.mcap, policy: sometimes}\n").find("record: invalid 'policy': 'sometimes' (must be block or drop)"), std::string::npos);
  EXPECT_NE(errors("record: {path: a.mcap, queue: 0}\n").find("record: invalid 'queue': '0'"), std::string::npos);
  EXPECT_NE(errors("record: a.mcap\n").find("'record' must be a mapping"), std::string::npos);
}

TEST(RecordFiles, CutFilesReadUpToTheirLastCompleteChunk) {
  const auto path = kTmp / "cut_source.mcap";
  std::ofstream(kTmp / "cut.yaml") << "stages:\n  n: {type: core.counter, params: {count: 200}}\n"
                                      "  x: {type: core.affine, params: {scale: 2}, inputs: {in: n.out}}\n"
                                      "  w: {type: core.jsonl_writer, params: {path: cut.jsonl}, inputs: {in: x.out}}\n";
  const Cli run = sgflow_cli("run cut.yaml --quiet --no-stats --record '" + path.string() +
                             "' --record-compression none --record-chunk-bytes 400");
  ASSERT_EQ(run.code, 0) << run.err;
  const std::string bytes = slurp(path);
  const auto records = top_records(bytes);
  std::vector<std::size_t> chunks;
  std::size_t first_chunk_end = 0;  // after its message indexes
  for (std::size_t i = 0; i < records.size(); ++i) {
    const auto [at, op, len] = records[i];
    if (op == 0x06) chunks.push_back(at);
    if (chunks.size() == 1 && (op == 0x06 || op == 0x07)) first_chunk_end = at + len;
  }
  ASSERT_GE(chunks.size(), 3u) << "the graph should fill several 400-byte chunks";
  struct Cut {
    std::size_t at;
    std::uint64_t complete;
  };
  const std::size_t second = chunks[1];
  const std::size_t second_len = std::get<2>(*std::find_if(records.begin(), records.end(), [&](const auto& r) { return std::get<0>(r) == second; }));
  for (const Cut cut : {Cut{first_chunk_end, 1}, Cut{second + 5, 1}, Cut{second + second_len / 2, 1}, Cut{second + second_len, 2}}) {
    const auto cut_path = kTmp / ("cut_" + std::to_string(cut.at) + ".mcap");
    spit(cut_path, std::string_view(bytes).substr(0, cut.at));
    const Cli info = sgflow_cli("record info '" + cut_path.string() + "'");
    EXPECT_EQ(info.code, 0) << "cut at " << cut.at << ": " << info.err;
    EXPECT_NE(info.out.find("summary missing: file was not closed (read " + std::to_string(cut.complete) + " complete chunks"), std::string::npos)
        << "cut at " << cut.at << ":\n" << info.out;
    const Cli cat = sgflow_cli("record cat '" + cut_path.string() + "' --channel n.out");
    EXPECT_EQ(cat.code, 0) << cat.err;
  }
  // A flipped byte in the first chunk's records: its CRC names the chunk's offset.
  std::string corrupt = bytes;
  const auto [at0, op0, len0] = *std::find_if(records.begin(), records.end(), [&](const auto& r) { return std::get<0>(r) == chunks[0]; });
  corrupt[at0 + len0 - 3] ^= 0x40;
  spit(kTmp / "corrupt.mcap", corrupt);
  const Cli bad = sgflow_cli("record info corrupt.mcap");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.err.find("the chunk at byte " + std::to_string(chunks[0])), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("CRC-32"), std::string::npos) << bad.err;
  // Not MCAP at all; empty.
  spit(kTmp / "garbage.mcap", "this is not a recording, just text\n");
  const Cli garbage = sgflow_cli("record info garbage.mcap");
  EXPECT_EQ(garbage.code, 1);
  EXPECT_NE(garbage.err.find("not an MCAP file"), std::string::npos) << garbage.err;
  spit(kTmp / "empty.mcap", "");
  EXPECT_EQ(sgflow_cli("record info empty.mcap").code, 1);
  EXPECT_EQ(sgflow_cli("record info no_such_file.mcap").code, 1);
  // A record whose length runs past its chunk's records: an error with the offset, not a crash.
  // An unknown (private) opcode in the data section is skipped, as the specification says.
  const std::size_t after_header = std::get<0>(records[0]) + std::get<2>(records[0]);
  std::string with_private = bytes.substr(0, after_header);
  with_private += std::string("\x80\x03\x00\x00\x00\x00\x00\x00\x00xyz", 12);
  with_private += bytes.substr(after_header);
  spit(kTmp / "private.mcap", with_private);
  const Cli priv = sgflow_cli("record info private.mcap");
  EXPECT_EQ(priv.code, 0) << priv.err;
  // Every truncation of the first kilobytes is handled (no crash, exit 0 or 1).
  for (std::size_t at = 0; at < std::min<std::size_t>(bytes.size(), 600); at += 37) {
    spit(kTmp / "prefix.mcap", std::string_view(bytes).substr(0, at));
    const Cli c = sgflow_cli("record info prefix.mcap");
    EXPECT_TRUE(c.code == 0 || c.code == 1) << at << ": " << c.code << " " << c.err;
  }
}

// Found by fuzz_mcap (tests/fuzz): a chunk and its zstd frame header that both claim 2 GiB, with a frame
// that holds nothing. The reader allocated and zeroed the whole claim before decompressing (a 94-byte file
// took 15 GiB); now its buffer grows only with what the frame produces, and the file is a clear error.
TEST(RecordFiles, AChunkClaimingGigabytesAllocatesOnlyWhatItsFrameHolds) {
  auto le = [](std::string& out, std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
  };
  auto record = [&](std::uint8_t op, const std::string& body) {
    std::string r(1, static_cast<char>(op));
    le(r, body.size(), 8);
    return r + body;
  };
  const std::uint64_t claim = std::uint64_t{2} << 30;
  std::string frame("\x28\xb5\x2f\xfd\xe0", 5);  // zstd magic; single segment, 8-byte content size
  le(frame, claim, 8);
  frame += std::string("\x01\x00\x00", 3);  // the last block: raw, empty
  std::string chunk;
  le(chunk, 0, 8);
  le(chunk, 0, 8);
  le(chunk, claim, 8);  // uncompressed_size
  le(chunk, 0, 4);      // no CRC
  le(chunk, 4, 4);
  chunk += "zstd";
  le(chunk, frame.size(), 8);
  chunk += frame;
  const std::string header = record(0x01, std::string(8, '\0'));
  const std::string file = std::string("\x89MCAP0\r\n", 8) + header + record(0x06, chunk);
  spit(kTmp / "claims_2gib.mcap", file);
  rusage before{};
  getrusage(RUSAGE_SELF, &before);
  try {
    (void)detail::scan_mcap((kTmp / "claims_2gib.mcap").string(), [](const detail::McapChannelInfo&, const detail::McapSchemaInfo*) {},
                            [](const detail::McapMessageView&) { return true; });
    ADD_FAILURE() << "a chunk whose frame holds nothing was read";
  } catch (const detail::McapError& e) {
    EXPECT_NE(std::string(e.what()).find("the chunk at byte " + std::to_string(8 + header.size())), std::string::npos) << e.what();
  }
  rusage after{};
  getrusage(RUSAGE_SELF, &after);
  EXPECT_LT(after.ru_maxrss - before.ru_maxrss, 256 * 1024) << "kB of peak RSS for a " << file.size() << "-byte file";
  const Cli info = sgflow_cli("record info claims_2gib.mcap");
  EXPECT_EQ(info.code, 1) << info.err;
}

TEST(RecordFiles, ForeignChannelsAreClearErrorsNamingTheChannel) {
  auto write = [](const std::filesystem::path& path, const std::string& encoding, const std::string& hash) {
    detail::McapWriter w;
    w.open(path.string(), "", "test", detail::McapWriter::Compression::kNone, 1 << 20);
    const auto s = w.add_schema("sgflow::edge::msg_Int", encoding, "struct X {};");
    const auto c = w.add_channel(s, "a.out", "cdr", {{"sgflow.type", "sgflow.msg.Int"}, {"sgflow.idl_hash", hash}});
    const char data[8] = {};
    w.add_message(c, 0, 1, 1, data, sizeof data);
    w.close();
  };
  const std::string ours = detail::hex64(type_info<msg::Int>().hash);
  write(kTmp / "ros.mcap", "ros2msg", ours);
  Cli c = sgflow_cli("record info ros.mcap");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("channel 'a.out'"), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("unknown schema encoding 'ros2msg'"), std::string::npos) << c.err;
  write(kTmp / "other_idl.mcap", "omgidl", "0123456789abcdef");
  c = sgflow_cli("record info other_idl.mcap");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("channel 'a.out'"), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("IDL hash 0123456789abcdef"), std::string::npos) << c.err;
  // The right schema but bytes that are not an envelope: cat says which channel and message.
  write(kTmp / "short.mcap", "omgidl", ours);
  c = sgflow_cli("record cat short.mcap --channel a.out");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("channel 'a.out'"), std::string::npos) << c.err;
}

TEST(RecordFiles, AKilledRunLeavesAFileReadableUpToItsLastCompleteChunk) {
  const auto g = kTmp / "forever.yaml";
  std::ofstream(g) << "stages:\n  n: {type: core.counter, params: {count: 0, rate_hz: 20000}}\n"
                      "  x: {type: core.affine, params: {scale: 2}, inputs: {in: n.out}}\n"
                      "  w: {type: core.jsonl_writer, params: {path: killed.jsonl}, inputs: {in: x.out}}\n";
  const auto path = kTmp / "killed.mcap";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (chdir(kTmp.c_str()) != 0) _exit(99);
    FILE* e = std::freopen((kTmp / "killed.err").c_str(), "w", stderr);
    (void)e;
    execl(SGFLOW_BINARY, "sgflow", "run", g.c_str(), "--record", path.c_str(), "--record-chunk-bytes", "4096", static_cast<char*>(nullptr));
    _exit(98);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::filesystem::exists(path) ? std::filesystem::file_size(path) < 8000 : true) {
    if (std::chrono::steady_clock::now() > deadline) break;
    usleep(10'000);
  }
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << slurp(kTmp / "killed.err");
  const Cli info = sgflow_cli("record info killed.mcap");
  EXPECT_EQ(info.code, 0) << info.err;
  EXPECT_NE(info.out.find("summary missing: file was not closed"), std::string::npos) << info.out;
  const ReadBack b = read_back(path);
  EXPECT_FALSE(b.scan.summary);
  EXPECT_GE(b.scan.chunks, 1u);
  ASSERT_TRUE(b.by_topic.count("x.out"));
  const auto& x = b.by_topic.at("x.out");
  for (std::size_t i = 0; i < x.size(); ++i) ASSERT_EQ(x[i].packet.as<msg::Int>()->value, 2 * static_cast<std::int64_t>(i));
}
