// The SDK's collecting sink (sgflow/testing.hpp): a stage type whose instances keep what they receive
// in a store shared with the Collector that installed it.
#include <sgflow/testing.hpp>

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
