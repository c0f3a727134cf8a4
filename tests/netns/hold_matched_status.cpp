// Fault injection for tests/netns/link_outage.sh --hold-matched-status (issue 23): an LD_PRELOAD library
// that holds Fast DDS 2.9's update of a DataWriter's publication-matched status for 300 ms
// (SGFLOW_HOLD_MS) after a reader's removal, in the thread that removes the reader, while the rest of
// the process goes on. Fast DDS removes the reader (from then on wait_for_acknowledgments says that
// everything is acknowledged and a full KEEP_ALL history drops its oldest sample on the next write)
// before it updates the matched count and calls the listener; a loaded machine that preempts that
// thread in between opens the same window. Only the first SGFLOW_HOLD_COUNT (default 3) removals are
// held: those of the outage, not those of the shutdown. The interposed function is one libfastrtps
// calls through its PLT; under another Fast DDS it is never called and the test says so.
#include <dlfcn.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>

namespace {
// eprosima::fastdds::dds::MatchedStatus (PublicationMatchedStatus's base, no virtual members).
struct MatchedStatus {
  std::int32_t total_count, total_count_change, current_count, current_count_change;
};
using Update = void (*)(void*, const MatchedStatus&);
constexpr const char* kSymbol =
    "_ZN8eprosima7fastdds3dds14DataWriterImpl33update_publication_matched_statusERKNS1_24PublicationMatchedStatusE";
std::atomic<int> held{0};

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::atoi(v) : fallback;
}
}  // namespace

// eprosima::fastdds::dds::DataWriterImpl::update_publication_matched_status(const PublicationMatchedStatus&)
extern "C" void _ZN8eprosima7fastdds3dds14DataWriterImpl33update_publication_matched_statusERKNS1_24PublicationMatchedStatusE(
    void* self, const MatchedStatus& status) {
  static const Update next = reinterpret_cast<Update>(dlsym(RTLD_NEXT, kSymbol));
  if (status.current_count_change < 0 && held.fetch_add(1) < env_int("SGFLOW_HOLD_COUNT", 3)) {
    std::fprintf(stderr, "hold_matched_status: holding a writer's matched-status update (a reader was removed)\n");
    usleep(static_cast<useconds_t>(1000 * env_int("SGFLOW_HOLD_MS", 300)));
  }
  next(self, status);
}
