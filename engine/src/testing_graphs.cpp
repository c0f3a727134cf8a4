// The SDK's collecting sink and feeding source (sgflow/testing.hpp): stage types whose instances share
// their store (what was received) or queue (what to emit) with the Collector or Feeder that installed them.
#include <sgflow/testing.hpp>

#include <algorithm>
#include <map>
#include <mutex>

namespace sgflow::testing {

struct Collector::Store {
  mutable std::mutex mutex;
  std::map<std::string, std::vector<Packet>, std::less<>> packets;
};

namespace {

class CollectStage : public Stage {
 public:
  explicit CollectStage(Collector sink) : sink_(std::move(sink)) {}
  Status open(const Params& p) override {
    key_ = p.get<std::string>("key");
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (const Packet* p = ctx.packet("in")) sink_.add(key_, *p);
    return Status::ok();
  }

 private:
  Collector sink_;
  std::string key_;
};

}  // namespace

Collector::Collector() : store_(std::make_shared<Store>()) {}

void Collector::install(PluginRegistry& registry, std::string type) const {
  Contract c("keeps every message it receives, by its key, for the test or evaluation that installed it");
  c.inputs.push_back(PortSpec{"in", std::string(kAnyType), "anything", false, {}});
  c.param("key", "default", "where the messages are kept");
  const Collector sink = *this;
  registry.add_stage(StageDescriptor{std::move(type), [c] { return c; },
                                     [sink]() -> std::unique_ptr<Stage> { return std::make_unique<CollectStage>(sink); }});
}

void Collector::add(std::string_view key, const Packet& packet) {
  std::lock_guard lock(store_->mutex);
  auto it = store_->packets.find(key);
  if (it == store_->packets.end()) it = store_->packets.emplace(std::string(key), std::vector<Packet>{}).first;
  it->second.push_back(packet);
}

std::vector<Packet> Collector::packets(std::string_view key) const {
  std::lock_guard lock(store_->mutex);
  auto it = store_->packets.find(key);
  return it == store_->packets.end() ? std::vector<Packet>{} : it->second;
}

std::size_t Collector::size(std::string_view key) const {
  std::lock_guard lock(store_->mutex);
  auto it = store_->packets.find(key);
  return it == store_->packets.end() ? 0 : it->second.size();
}

std::vector<Packet> Collector::take_packets(std::string_view key) {
  std::lock_guard lock(store_->mutex);
  auto it = store_->packets.find(key);
  if (it == store_->packets.end()) return {};
  std::vector<Packet> out = std::move(it->second);
  store_->packets.erase(it);
  return out;
}

void Collector::clear() {
  std::lock_guard lock(store_->mutex);
  store_->packets.clear();
}

}  // namespace sgflow::testing

namespace sgflow::testing {

struct Feeder::Queue {
  mutable std::mutex mutex;
  std::vector<PortSpec> outputs;
  std::vector<std::pair<std::string, Packet>> packets;  // in the order pushed
  std::map<std::string, std::uint64_t, std::less<>> next_sequence;
};

namespace {

class FeedStage : public Stage {
 public:
  explicit FeedStage(std::shared_ptr<Feeder::Queue> queue) : queue_(std::move(queue)) {}
  Status open(const Params&) override {
    std::lock_guard lock(queue_->mutex);
    packets_ = std::move(queue_->packets);
    queue_->packets.clear();
    queue_->next_sequence.clear();
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (next_ >= packets_.size()) return Status::stop();
    auto& [port, packet] = packets_[next_++];
    packet.header.stamp_ns = ctx.default_header().stamp_ns;
    packet.header.origin = ctx.default_header().origin;
    ctx.emit_packet(port, std::move(packet));
    return next_ >= packets_.size() ? Status::stop() : Status::ok();
  }

 private:
  std::shared_ptr<Feeder::Queue> queue_;
  std::vector<std::pair<std::string, Packet>> packets_;
  std::size_t next_ = 0;
};

}  // namespace

Feeder::Feeder() : queue_(std::make_shared<Queue>()) {}

Feeder& Feeder::add_output(std::string port, std::string type) {
  std::lock_guard lock(queue_->mutex);
  queue_->outputs.push_back(PortSpec{std::move(port), std::move(type), "fed messages", false, {}});
  return *this;
}

void Feeder::install(PluginRegistry& registry, std::string type) const {
  Contract c("emits the messages its test or evaluation pushed, in order, then ends its stream");
  {
    std::lock_guard lock(queue_->mutex);
    c.outputs = queue_->outputs;
  }
  auto queue = queue_;
  registry.add_stage(StageDescriptor{std::move(type), [c] { return c; },
                                     [queue]() -> std::unique_ptr<Stage> { return std::make_unique<FeedStage>(queue); }});
}

void Feeder::push_packet(std::string_view port, Packet packet) {
  std::lock_guard lock(queue_->mutex);
  const bool declared = std::any_of(queue_->outputs.begin(), queue_->outputs.end(), [&](const PortSpec& p) { return p.name == port; });
  if (!declared) throw std::invalid_argument("Feeder: no output '" + std::string(port) + "' was declared");
  auto it = queue_->next_sequence.find(port);
  if (it == queue_->next_sequence.end()) it = queue_->next_sequence.emplace(std::string(port), 0).first;
  packet.header.sequence = it->second++;
  queue_->packets.emplace_back(std::string(port), std::move(packet));
}

std::size_t Feeder::pending() const {
  std::lock_guard lock(queue_->mutex);
  return queue_->packets.size();
}

}  // namespace sgflow::testing
