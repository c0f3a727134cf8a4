// A user-space impaired link between two network namespaces, for kernels built without sch_netem (as
// this sandbox's): tests/netns/two_hosts.sh runs it where `tc qdisc add ... netem` is refused.
//
// It opens one TUN device in each namespace (IFF_TUN, no packet information: every read is one IP
// packet the namespace's kernel routed to the device) and forwards each packet to the other device after
// the impairments netem applies on egress, drawn independently per packet and direction:
//   --loss P       drop with probability P %;
//   --delay-ms D   hold for D ms, plus a uniform jitter in [-J, +J] ms (--jitter-ms J); held packets
//                  leave in order of their release time, so jitter alone reorders packets;
//   --reorder R    send R % of the packets that are not dropped at once (netem's `reorder`: those
//                  overtake the held ones).
// The script gives the devices their point-to-point addresses once the emulator prints "ready"; the
// devices vanish with the emulator's descriptors. Nothing leaves the two namespaces.
//
// On SIGTERM or SIGINT it prints, per direction, the packets read, dropped, sent at once, delivered,
// delivered after a packet read later (reordered as seen by the receiver), and the measured mean and
// maximum hold, then exits 0. Exit 2: bad arguments; 3: a namespace or TUN device could not be opened.
//   sgflow_link_emulator --ns NS_A --dev DEV_A --ns NS_B --dev DEV_B [--loss P] [--delay-ms D]
//                        [--jitter-ms J] [--reorder R] [--seed S]
#include <fcntl.h>
#include <linux/if.h>
#include <linux/if_tun.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <queue>
#include <random>
#include <string>
#include <vector>

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

using Clock = std::chrono::steady_clock;

struct Options {
  std::string ns[2], dev[2];
  double loss = 0, delay_ms = 0, jitter_ms = 0, reorder = 0;
  std::uint64_t seed = 1;
};

struct Held {
  Clock::time_point release;
  std::uint64_t order;  // read order within its direction: ties and the reordering count
  Clock::time_point read_at;
  int to;  // the device it is written to
  std::vector<unsigned char> bytes;
  bool operator>(const Held& o) const { return release != o.release ? release > o.release : order > o.order; }
};

struct Direction {
  std::uint64_t read = 0, dropped = 0, at_once = 0, delivered = 0, reordered = 0, write_errors = 0;
  std::uint64_t next_order = 0, highest_delivered = 0;
  bool any_delivered = false;
  double hold_sum_ms = 0, hold_max_ms = 0;
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr,
               "sgflow_link_emulator: %s\n"
               "usage: sgflow_link_emulator --ns NS_A --dev DEV_A --ns NS_B --dev DEV_B [--loss PERCENT]\n"
               "         [--delay-ms MS] [--jitter-ms MS] [--reorder PERCENT] [--seed N]\n",
               why);
  std::exit(2);
}

double number(const char* flag, const char* text, double lo, double hi) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text, &end);
  if (errno != 0 || end == text || *end != '\0' || !(v >= lo && v <= hi)) {
    std::fprintf(stderr, "sgflow_link_emulator: %s '%s' is not a number in [%g, %g]\n", flag, text, lo, hi);
    std::exit(2);
  }
  return v;
}

Options parse(int argc, char** argv) {
  Options o;
  int n_ns = 0, n_dev = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) usage(("'" + a + "' needs a value").c_str());
    const char* v = argv[++i];
    if (a == "--ns") {
      if (n_ns == 2) usage("--ns given more than twice");
      o.ns[n_ns++] = v;
    } else if (a == "--dev") {
      if (n_dev == 2) usage("--dev given more than twice");
      if (std::strlen(v) >= IFNAMSIZ) usage("a device name is longer than 15 characters");
      o.dev[n_dev++] = v;
    } else if (a == "--loss") {
      o.loss = number("--loss", v, 0, 100);
    } else if (a == "--delay-ms") {
      o.delay_ms = number("--delay-ms", v, 0, 10000);
    } else if (a == "--jitter-ms") {
      o.jitter_ms = number("--jitter-ms", v, 0, 10000);
    } else if (a == "--reorder") {
      o.reorder = number("--reorder", v, 0, 100);
    } else if (a == "--seed") {
      o.seed = static_cast<std::uint64_t>(number("--seed", v, 0, 1e15));
    } else {
      usage(("unknown option '" + a + "'").c_str());
    }
  }
  if (n_ns != 2 || n_dev != 2) usage("two --ns and two --dev are needed");
  if (o.jitter_ms > o.delay_ms) usage("--jitter-ms must not exceed --delay-ms");
  return o;
}

// Opens DEV as a TUN device inside network namespace NS (the calling thread enters it and returns).
int open_tun_in(const std::string& ns, const std::string& dev, int home_ns) {
  const std::string path = "/run/netns/" + ns;
  const int ns_fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (ns_fd < 0) {
    std::fprintf(stderr, "sgflow_link_emulator: cannot open %s: %s\n", path.c_str(), std::strerror(errno));
    std::exit(3);
  }
  if (::setns(ns_fd, CLONE_NEWNET) != 0) {
    std::fprintf(stderr, "sgflow_link_emulator: cannot enter %s: %s\n", ns.c_str(), std::strerror(errno));
    std::exit(3);
  }
  ::close(ns_fd);
  const int fd = ::open("/dev/net/tun", O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    std::fprintf(stderr, "sgflow_link_emulator: cannot open /dev/net/tun: %s\n", std::strerror(errno));
    std::exit(3);
  }
  ifreq ifr{};
  ifr.ifr_flags = IFF_TUN | IFF_NO_PI;
  std::strncpy(ifr.ifr_name, dev.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd, TUNSETIFF, &ifr) != 0) {
    std::fprintf(stderr, "sgflow_link_emulator: cannot create TUN device %s in %s: %s\n", dev.c_str(), ns.c_str(),
                 std::strerror(errno));
    std::exit(3);
  }
  if (::setns(home_ns, CLONE_NEWNET) != 0) {
    std::fprintf(stderr, "sgflow_link_emulator: cannot return to the first namespace: %s\n", std::strerror(errno));
    std::exit(3);
  }
  return fd;
}

void report(const Options& o, const Direction (&dir)[2]) {
  for (int d = 0; d < 2; ++d) {
    const Direction& s = dir[d];
    std::printf("%s -> %s: read %llu, dropped %llu, sent at once %llu, delivered %llu, reordered %llu, "
                "mean hold %.1f ms, max %.1f ms%s\n",
                o.dev[d].c_str(), o.dev[1 - d].c_str(), static_cast<unsigned long long>(s.read),
                static_cast<unsigned long long>(s.dropped), static_cast<unsigned long long>(s.at_once),
                static_cast<unsigned long long>(s.delivered), static_cast<unsigned long long>(s.reordered),
                s.delivered != 0 ? s.hold_sum_ms / static_cast<double>(s.delivered) : 0.0, s.hold_max_ms,
                s.write_errors != 0 ? (", " + std::to_string(s.write_errors) + " write errors").c_str() : "");
  }
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  ::sigaction(SIGTERM, &sa, nullptr);
  ::sigaction(SIGINT, &sa, nullptr);

  const int home_ns = ::open("/proc/self/ns/net", O_RDONLY | O_CLOEXEC);
  if (home_ns < 0) {
    std::fprintf(stderr, "sgflow_link_emulator: cannot open /proc/self/ns/net: %s\n", std::strerror(errno));
    return 3;
  }
  const int fd[2] = {open_tun_in(o.ns[0], o.dev[0], home_ns), open_tun_in(o.ns[1], o.dev[1], home_ns)};
  std::printf("ready: %s in %s <-> %s in %s, loss %g %%, delay %g ms +- %g ms, reorder %g %%, seed %llu\n",
              o.dev[0].c_str(), o.ns[0].c_str(), o.dev[1].c_str(), o.ns[1].c_str(), o.loss, o.delay_ms,
              o.jitter_ms, o.reorder, static_cast<unsigned long long>(o.seed));
  std::fflush(stdout);

  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> percent(0.0, 100.0);
  std::uniform_real_distribution<double> jitter(-o.jitter_ms, o.jitter_ms);
  std::priority_queue<Held, std::vector<Held>, std::greater<>> held;
  Direction dir[2];
  std::vector<unsigned char> buffer(65536);

  while (g_stop == 0) {
    const auto now = Clock::now();
    // Everything due leaves, in release order.
    while (!held.empty() && held.top().release <= now) {
      const Held& h = held.top();
      Direction& s = dir[1 - h.to];
      if (::write(fd[h.to], h.bytes.data(), h.bytes.size()) < 0) {
        ++s.write_errors;  // e.g. the device is down; the packet is lost as on a real link
      } else {
        ++s.delivered;
        if (s.any_delivered && h.order < s.highest_delivered) ++s.reordered;
        if (!s.any_delivered || h.order > s.highest_delivered) s.highest_delivered = h.order;
        s.any_delivered = true;
        const double ms = std::chrono::duration<double, std::milli>(now - h.read_at).count();
        s.hold_sum_ms += ms;
        if (ms > s.hold_max_ms) s.hold_max_ms = ms;
      }
      held.pop();
    }
    timespec timeout{0, 200'000'000};
    if (!held.empty()) {
      const auto wait = std::chrono::duration_cast<std::chrono::nanoseconds>(held.top().release - now).count();
      timeout = {static_cast<time_t>(wait / 1'000'000'000), static_cast<long>(wait % 1'000'000'000)};
    }
    pollfd pfd[2] = {{fd[0], POLLIN, 0}, {fd[1], POLLIN, 0}};
    const int n = ::ppoll(pfd, 2, &timeout, nullptr);
    if (n < 0) {
      if (errno == EINTR) continue;
      std::fprintf(stderr, "sgflow_link_emulator: poll: %s\n", std::strerror(errno));
      return 3;
    }
    for (int from = 0; from < 2; ++from) {
      if ((pfd[from].revents & POLLIN) == 0) continue;
      for (;;) {
        const ssize_t got = ::read(fd[from], buffer.data(), buffer.size());
        if (got <= 0) break;  // EAGAIN: drained
        Direction& s = dir[from];
        ++s.read;
        const std::uint64_t order = s.next_order++;
        if (o.loss > 0 && percent(rng) < o.loss) {
          ++s.dropped;
          continue;
        }
        const auto at = Clock::now();
        double hold_ms = o.delay_ms + (o.jitter_ms > 0 ? jitter(rng) : 0.0);
        if (o.reorder > 0 && percent(rng) < o.reorder) {
          hold_ms = 0;
          ++s.at_once;
        }
        const auto release = at + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(hold_ms));
        held.push(Held{release, order, at, 1 - from, std::vector<unsigned char>(buffer.begin(), buffer.begin() + got)});
      }
    }
  }
  report(o, dir);
  return 0;
}
