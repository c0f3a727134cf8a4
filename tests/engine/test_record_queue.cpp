// The recorder's hand-off (engine/src/record_queue.hpp): one lock-free lane per producer plus a shared
// one. Run under TSan too (build-tsan): every test has producers and the consumer on their own threads.
#include "record_queue.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <thread>
#include <vector>

namespace {

using sgflow::detail::RecordQueue;
using namespace std::chrono_literals;

struct Item {
  int producer = -1;
  int index = -1;
  std::shared_ptr<int> payload;
};
using Queue = RecordQueue<Item>;

// Pops on its own thread until the queue is closed and empty.
struct Consumer {
  explicit Consumer(Queue& q) : thread([&q, this] {
    while (q.pop(items)) {
    }
  }) {}
  std::vector<Item> items;
  std::thread thread;
};

TEST(RecordQueue, BlockLosesNothingAndKeepsEachProducersOrder) {
  constexpr int kProducers = 4, kShared = 2, kEach = 20000;
  Queue q(kProducers, 8, false, 4, 1ms);  // a tiny queue: producers wait often
  Consumer c(q);
  std::vector<std::thread> producers;
  for (int p = 0; p < kProducers + kShared; ++p) {
    producers.emplace_back([&q, p] {
      // Producers 0..3 own lanes 0..3; the others share the shared lane.
      const std::size_t lane = p < kProducers ? static_cast<std::size_t>(p) : q.lanes();
      for (int i = 0; i < kEach; ++i) EXPECT_EQ(q.push(lane, Item{p, i, nullptr}), Queue::Pushed::kQueued);
    });
  }
  for (auto& t : producers) t.join();
  q.close();
  c.thread.join();
  ASSERT_EQ(c.items.size(), static_cast<std::size_t>((kProducers + kShared) * kEach));
  std::vector<int> next(kProducers + kShared, 0);
  for (const Item& it : c.items) {
    ASSERT_EQ(it.index, next[static_cast<std::size_t>(it.producer)]) << "producer " << it.producer;
    ++next[static_cast<std::size_t>(it.producer)];
  }
  EXPECT_EQ(q.dropped(), 0u);
}

TEST(RecordQueue, ItemsComeInTheOrderTheyWerePushedAcrossLanes) {
  // A baton passed between threads: push k happens after push k-1 (on another lane), so the consumer
  // must see 0, 1, 2, ... whichever lanes they are in.
  constexpr int kThreads = 3, kTotal = 6000;
  Queue q(kThreads, 64, false, 16, 1ms);
  Consumer c(q);
  std::atomic<int> turn{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (;;) {
        int k = turn.load(std::memory_order_acquire);
        while (k < kTotal && k % kThreads != t) {
          std::this_thread::yield();  // more threads than cores: let the one whose turn it is run
          k = turn.load(std::memory_order_acquire);
        }
        if (k >= kTotal) return;
        EXPECT_EQ(q.push(static_cast<std::size_t>(t), Item{t, k, nullptr}), Queue::Pushed::kQueued);
        turn.store(k + 1, std::memory_order_release);
      }
    });
  }
  for (auto& t : threads) t.join();
  q.close();
  c.thread.join();
  ASSERT_EQ(c.items.size(), static_cast<std::size_t>(kTotal));
  for (int k = 0; k < kTotal; ++k) ASSERT_EQ(c.items[static_cast<std::size_t>(k)].index, k);
}

TEST(RecordQueue, DropCountsExactlyWhatItRefused) {
  {
    // No consumer yet: a lane of 4 takes 4 of 10, the shared lane 4 of 5.
    Queue q(1, 4, true, 256, 1ms);
    int refused = 0;
    for (int i = 0; i < 10; ++i) refused += q.push(0, Item{0, i, nullptr}) == Queue::Pushed::kDropped ? 1 : 0;
    for (int i = 0; i < 5; ++i) refused += q.push(7, Item{1, i, nullptr}) == Queue::Pushed::kDropped ? 1 : 0;
    EXPECT_EQ(refused, 7);
    EXPECT_EQ(q.dropped(), 7u);
    q.close();
    std::vector<Item> out;
    while (q.pop(out)) {
    }
    ASSERT_EQ(out.size(), 8u);
    for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(out[i].index, static_cast<int>(i));
  }
  {
    // With a consumer: what was queued arrives, what was refused is counted, nothing else.
    constexpr int kProducers = 3, kEach = 50000;
    Queue q(kProducers, 2, true, 1, 1ms);
    Consumer c(q);
    std::atomic<std::uint64_t> queued{0};
    std::vector<std::thread> producers;
    for (int p = 0; p < kProducers; ++p) {
      producers.emplace_back([&, p] {
        for (int i = 0; i < kEach; ++i) queued += q.push(static_cast<std::size_t>(p), Item{p, i, nullptr}) == Queue::Pushed::kQueued ? 1u : 0u;
      });
    }
    for (auto& t : producers) t.join();
    q.close();
    c.thread.join();
    EXPECT_EQ(c.items.size(), queued.load());
    EXPECT_EQ(queued.load() + q.dropped(), static_cast<std::uint64_t>(kProducers * kEach));
  }
}

TEST(RecordQueue, CloseDrainsWhatIsQueuedAndFreesTheRest) {
  auto payload = std::make_shared<int>(7);
  std::weak_ptr<int> watch = payload;
  {
    Queue q(2, 16, false, 256, 1h);  // never woken by time: close() must wake the consumer
    Consumer c(q);
    for (int i = 0; i < 10; ++i) ASSERT_EQ(q.push(static_cast<std::size_t>(i % 2), Item{i % 2, i, payload}), Queue::Pushed::kQueued);
    q.close();
    c.thread.join();
    ASSERT_EQ(c.items.size(), 10u);
    for (int i = 0; i < 10; ++i) EXPECT_EQ(c.items[static_cast<std::size_t>(i)].index, i);
    EXPECT_EQ(q.push(0, Item{0, 10, payload}), Queue::Pushed::kClosed);
  }
  {
    Queue q(1, 4, false, 256, 1ms);
    for (int i = 0; i < 3; ++i) q.push(0, Item{0, i, payload});
  }  // destroyed with items never popped: their payloads are released
  payload.reset();
  EXPECT_TRUE(watch.expired());
}

TEST(RecordQueue, AProducerWaitingForRoomReturnsAtClose) {
  Queue q(1, 2, false, 256, 1ms);
  ASSERT_EQ(q.push(0, Item{0, 0, nullptr}), Queue::Pushed::kQueued);
  ASSERT_EQ(q.push(0, Item{0, 1, nullptr}), Queue::Pushed::kQueued);
  std::atomic<bool> returned{false};
  Queue::Pushed result = Queue::Pushed::kQueued;
  std::thread blocked([&] {
    result = q.push(0, Item{0, 2, nullptr});
    returned = true;
  });
  std::this_thread::sleep_for(50ms);
  EXPECT_FALSE(returned.load());  // no consumer: the lane stays full
  q.close();
  blocked.join();
  EXPECT_EQ(result, Queue::Pushed::kClosed);
  std::vector<Item> out;
  while (q.pop(out)) {
  }
  EXPECT_EQ(out.size(), 2u);
}

TEST(RecordQueue, AFullBatchWakesTheConsumerBeforeItsLinger) {
  Queue q(1, 64, false, 4, 1h);
  std::vector<Item> out;
  std::thread producer([&] {
    std::this_thread::sleep_for(20ms);  // the consumer is asleep by then (or finds the items at once)
    for (int i = 0; i < 4; ++i) q.push(0, Item{0, i, nullptr});
  });
  const auto start = std::chrono::steady_clock::now();
  while (out.size() < 4) ASSERT_TRUE(q.pop(out));
  EXPECT_LT(std::chrono::steady_clock::now() - start, 30s);
  producer.join();
  q.close();
}

}  // namespace
