// Internal: the hand-off from the workers to the recorder's thread (recorder.hpp).
//
// One lane per producer (a worker of the scheduler), each a bounded single-producer single-consumer
// ring: a push is one atomic increment of a shared sequence, plain stores into a slot nobody else
// touches, and a release store of the lane's head. No lock is taken, and the consumer never writes a
// line the producer reads on every push (it writes its tail once per round). Threads that are not
// workers share one more lane, behind a mutex.
//
// Order: every item takes the next number of one sequence when it is pushed, and the consumer takes
// items in that order across lanes, so what it sees is the order the pushes happened in (an item
// pushed after another, in the happens-before sense, comes after it). An item takes its number only
// once its slot is certain, so a number is never left unused (a gap the consumer would wait on).
//
// Policies: block makes a producer whose lane is full wait (on a condition variable) until the
// consumer frees a slot; drop counts the item and returns. The consumer sleeps until a lane holds
// `wake_batch` items, a producer waits for room, close() is called, or `linger` passes; a producer
// looks whether to wake it once per `wake_batch` pushes, so a push costs no system call.
//
// close() may be called only once nothing will push any more (the scheduler calls it after joining
// its workers); a producer that waits for room when it is called returns kClosed.
#pragma once

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <new>
#include <utility>
#include <vector>

namespace sgflow::detail {

template <class T>
class RecordQueue {
 public:
  enum class Pushed { kQueued, kDropped, kClosed };

  /// `lanes` producer lanes (0 .. lanes-1, one thread each) plus the shared one (any other index), each
  /// holding up to `capacity` items.
  RecordQueue(std::size_t lanes, std::size_t capacity, bool drop, std::size_t wake_batch, std::chrono::milliseconds linger)
      : capacity_(std::max<std::size_t>(1, capacity)),
        wake_batch_(std::clamp<std::size_t>(wake_batch, 1, capacity_)),
        drop_(drop),
        linger_(linger),
        lanes_(lanes + 1) {
    const std::size_t slots = std::bit_ceil(capacity_);
    for (Lane& l : lanes_) {
      l.slots = std::make_unique_for_overwrite<Slot[]>(slots);  // raw storage: not zeroed, pages touched as used
      l.mask = slots - 1;
    }
  }
  ~RecordQueue() {
    for (Lane& l : lanes_) {
      for (std::uint64_t i = l.c_tail; i != l.head.load(std::memory_order_acquire); ++i) std::destroy_at(l.entry(i));
    }
  }
  RecordQueue(const RecordQueue&) = delete;
  RecordQueue& operator=(const RecordQueue&) = delete;

  std::size_t lanes() const { return lanes_.size() - 1; }
  std::size_t capacity() const { return capacity_; }

  /// From producer `lane` (the only thread pushing to it; an index >= lanes() is the shared lane).
  Pushed push(std::size_t lane, T&& item) {
    if (lane >= lanes()) {
      std::lock_guard lock(shared_mutex_);
      return push_to(lanes_.back(), std::move(item));
    }
    return push_to(lanes_[lane], std::move(item));
  }

  /// From the consumer (one thread): waits (see above), then appends every item it can take, in push
  /// order, to `out`. Returns false once the queue is closed and nothing is left.
  bool pop(std::vector<T>& out) {
    {
      std::unique_lock lock(mutex_);
      if (!wake_requested_ && !closed_.load(std::memory_order_relaxed)) {
        sleeping_.store(true, std::memory_order_relaxed);
        // Against push_to's wake check: either that push sees sleeping_, or this sees its item. Both sides
        // do a read-modify-write of handshake_, which orders them (a fence would do, but ThreadSanitizer
        // does not model fences and GCC refuses them under it).
        handshake_.fetch_add(1, std::memory_order_seq_cst);
        if (!batch_waiting()) {
          consumer_cv_.wait_for(lock, linger_, [&] { return wake_requested_ || closed_.load(std::memory_order_relaxed); });
        }
        sleeping_.store(false, std::memory_order_relaxed);
      }
      wake_requested_ = false;
    }
    const bool closed = closed_.load(std::memory_order_acquire);
    const std::size_t before = out.size();
    drain(out);
    return !(closed && out.size() == before);
  }

  /// No more pushes (see above): the consumer drains what is left and pop() then returns false.
  void close() {
    {
      std::lock_guard lock(mutex_);
      closed_.store(true, std::memory_order_release);
    }
    consumer_cv_.notify_all();
    space_cv_.notify_all();
  }

  /// Items refused under policy drop.
  std::uint64_t dropped() const {
    std::uint64_t n = 0;
    for (const Lane& l : lanes_) n += l.dropped.load(std::memory_order_relaxed);
    return n;
  }

 private:
  struct Entry {
    std::uint64_t seq;
    T item;
  };
  struct Slot {
    alignas(Entry) std::byte bytes[sizeof(Entry)];
  };
  struct Lane {
    // Written by the producer on every push, read by the consumer once per round.
    alignas(64) std::atomic<std::uint64_t> head{0};
    std::uint64_t tail_seen = 0;  // producer's: the consumer's tail when last read
    std::uint64_t last_wake = 0;  // producer's: head when it last considered waking the consumer
    std::atomic<std::uint64_t> dropped{0};
    // Written by the consumer once per round.
    alignas(64) std::atomic<std::uint64_t> tail{0};
    std::uint64_t c_tail = 0;  // consumer's: its tail, ahead of `tail` while a round takes items
    std::uint64_t c_head = 0;  // consumer's: head when it last read it
    // Read-only after construction.
    alignas(64) std::unique_ptr<Slot[]> slots;
    std::uint64_t mask = 0;
    Entry* entry(std::uint64_t i) { return std::launder(reinterpret_cast<Entry*>(slots[i & mask].bytes)); }
  };

  Pushed push_to(Lane& l, T&& item) {
    if (closed_.load(std::memory_order_relaxed)) return Pushed::kClosed;
    const std::uint64_t h = l.head.load(std::memory_order_relaxed);  // only this thread writes it
    if (h - l.tail_seen >= capacity_) {
      l.tail_seen = l.tail.load(std::memory_order_acquire);
      if (h - l.tail_seen >= capacity_) {
        if (drop_) {
          l.dropped.store(l.dropped.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
          return Pushed::kDropped;
        }
        if (!wait_for_room(l, h)) return Pushed::kClosed;
      }
    }
    const std::uint64_t seq = sequence_.fetch_add(1, std::memory_order_relaxed);
    // The slot is raw storage (the consumer destroyed what was there): constructing reads nothing of it.
    ::new (static_cast<void*>(l.slots[h & l.mask].bytes)) Entry{seq, std::move(item)};
    l.head.store(h + 1, std::memory_order_release);
    if (h + 1 - l.last_wake >= wake_batch_) {  // once per wake_batch pushes
      l.last_wake = h + 1;
      handshake_.fetch_add(1, std::memory_order_seq_cst);
      if (sleeping_.load(std::memory_order_relaxed)) wake_consumer();
    }
    return Pushed::kQueued;
  }

  // The consumer's: a lane holds wake_batch items.
  bool batch_waiting() const {
    for (const Lane& l : lanes_) {
      if (l.head.load(std::memory_order_relaxed) - l.c_tail >= wake_batch_) return true;
    }
    return false;
  }

  void wake_consumer() {
    {
      std::lock_guard lock(mutex_);
      wake_requested_ = true;
    }
    consumer_cv_.notify_one();
  }

  // Policy block, lane full: wakes the consumer and waits until it frees a slot (true) or close() (false).
  bool wait_for_room(Lane& l, std::uint64_t h) {
    std::unique_lock lock(mutex_);
    waiting_.fetch_add(1, std::memory_order_seq_cst);
    wake_requested_ = true;
    consumer_cv_.notify_one();
    space_cv_.wait(lock, [&] {
      l.tail_seen = l.tail.load(std::memory_order_seq_cst);
      return h - l.tail_seen < capacity_ || closed_.load(std::memory_order_relaxed);
    });
    waiting_.fetch_sub(1, std::memory_order_relaxed);
    return h - l.tail_seen < capacity_;
  }

  void drain(std::vector<T>& out) {
    for (Lane& l : lanes_) l.c_head = l.head.load(std::memory_order_acquire);
    std::size_t from = 0;  // the lane that gave the last item: the next one is likely there too
    for (;;) {
      std::size_t found = lanes_.size();
      for (std::size_t k = 0; k < lanes_.size(); ++k) {
        const std::size_t i = (from + k) % lanes_.size();
        Lane& l = lanes_[i];
        if (l.c_tail != l.c_head && l.entry(l.c_tail)->seq == next_) {
          found = i;
          break;
        }
      }
      // None: every lane is empty, or the next number's push has not finished (its item comes next round).
      if (found == lanes_.size()) break;
      Lane& l = lanes_[found];
      Entry* e = l.entry(l.c_tail);
      out.push_back(std::move(e->item));
      std::destroy_at(e);
      ++l.c_tail;
      ++next_;
      from = found;
    }
    bool freed = false;
    for (Lane& l : lanes_) {
      if (l.tail.load(std::memory_order_relaxed) != l.c_tail) {
        l.tail.store(l.c_tail, std::memory_order_release);
        freed = true;
      }
    }
    if (!freed) return;
    // Against wait_for_room: either it sees the new tail, or this sees it waiting (and notifies under
    // the mutex it checks the tail under). The read-modify-write of waiting_ is ordered with the waiter's
    // increment of it, as a fence would be.
    if (waiting_.fetch_add(0, std::memory_order_seq_cst) > 0) {
      { std::lock_guard lock(mutex_); }
      space_cv_.notify_all();
    }
  }

  const std::size_t capacity_, wake_batch_;
  const bool drop_;
  const std::chrono::milliseconds linger_;
  std::vector<Lane> lanes_;
  // Each on its own cache line: what producers change, what they only read, what the consumer changes.
  alignas(64) std::atomic<std::uint64_t> sequence_{0};  // the next number a push takes
  alignas(64) std::atomic<bool> closed_{false};         // read by every push, written once
  alignas(64) std::uint64_t next_ = 0;                  // consumer's: the number it takes next
  alignas(64) std::atomic<bool> sleeping_{false};       // the consumer waits on consumer_cv_ (a hint: it also wakes every linger)
  std::atomic<int> waiting_{0};                         // producers in wait_for_room
  alignas(64) std::atomic<std::uint64_t> handshake_{0}; // orders the consumer's sleep with the producers' wake checks
  std::mutex mutex_;                                    // the consumer's sleep and the producers' waits
  bool wake_requested_ = false;        // guarded by mutex_
  std::condition_variable consumer_cv_, space_cv_;
  std::mutex shared_mutex_;            // producers on the shared lane
};

}  // namespace sgflow::detail
