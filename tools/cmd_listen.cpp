// rgbdvo listen: subscribe to the rgbdvo channels and print a line per second.
#ifdef RGBDVO_HAVE_LCM
#include "config/config.hpp"
#include "lcm/bus.hpp"
#include "tools/app/cli.hpp"
#include "tools/app/runtime.hpp"

#include <atomic>
#include <cerrno>
#include <cstring>
#include <chrono>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>

using namespace rgbdvo;

namespace {

const char* kHelp = R"(usage: rgbdvo listen [--lcm URL] [options]

Subscribes to the rgbdvo channels and prints one line per second: the latest pose, message
rates, gaps in the odometry sequence numbers, and the latest tuning event. At the end (count,
duration, end of a replayed log, or Ctrl-C) it prints one summary line of key=value pairs.

  --lcm URL            udpm://ADDR:PORT?ttl=N (default udpm://239.255.76.67:7667?ttl=0; needs a
                       multicast route) or file://LOG?mode=r[&speed=0] to read a recorded log.
                       memq:// is in-process only and cannot reach another process.
  --config FILE        take the URL and channel names from a run configuration's lcm: section
  --channels P,O,T     pose, odometry and tuning channel names (default
                       RGBDVO_POSE,RGBDVO_ODOMETRY,RGBDVO_TUNING; an empty item keeps the default)
  --count N            stop after N odometry messages
  --duration S         stop after S seconds
  --quiet              only the summary line
Exit codes: 0 done, 2 usage error, 1 runtime error (LCM URL cannot be opened).
)";

std::vector<std::string> splitComma(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : s) {
    if (ch == ',') {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += ch;
    }
  }
  out.push_back(cur);
  return out;
}

std::string secondLine(double t_s, const ListenerStats& st, const ListenerStats& prev, double dt_s) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(1) << "[" << std::setw(6) << t_s << " s] ";
  const double pose_rate = dt_s > 0 ? static_cast<double>(st.n_pose - prev.n_pose) / dt_s : 0;
  const double odo_rate = dt_s > 0 ? static_cast<double>(st.n_odometry - prev.n_odometry) / dt_s : 0;
  os << "pose " << pose_rate << "/s";
  if (st.have_pose)
    os << std::setprecision(3) << " xyz (" << st.pos[0] << ", " << st.pos[1] << ", " << st.pos[2] << ") m";
  os << std::setprecision(1) << " | odometry " << odo_rate << "/s";
  if (st.have_seq)
    os << " seq " << st.last_seq << " " << LcmListener::statusName(st.status) << " survivors " << st.n_loop2
       << " vo " << st.t_total_ms << " ms dropped " << st.dropped_frames << " skipped " << st.skipped_frames
       << " params v" << st.params_version;
  if (st.have_seq && st.covariance_valid) os << std::setprecision(2) << " sigma " << 1e3 * st.sigma_t_m << " mm" << std::setprecision(1);
  os << " | gaps " << st.gaps << " (" << st.missing << " missing)";
  if (st.out_of_order) os << " out-of-order " << st.out_of_order;
  os << " | tuning ";
  if (st.have_tuning)
    os << LcmListener::tuningKindName(st.tuning_kind) << " job " << st.tuning_job << " evals "
       << st.tuning_evaluations << (st.tuning_message.empty() ? "" : " \"" + st.tuning_message + "\"");
  else
    os << "none";
  return os.str();
}

// --channels P,O,T: at most three names; an empty item keeps the default.
void applyChannels(const std::string& list, LcmChannels& ch) {
  const auto parts = splitComma(list);
  if (parts.size() > 3) throw cli::UsageError("--channels '" + list + "': expected at most 3 names POSE,ODOMETRY,TUNING");
  if (parts.size() > 0 && !parts[0].empty()) ch.pose = parts[0];
  if (parts.size() > 1 && !parts[1].empty()) ch.odometry = parts[1];
  if (parts.size() > 2 && !parts[2].empty()) ch.tuning = parts[2];
}

// The summary line of key=value pairs; `end` is " end=log", " end=signal" or " end=limit".
void printListenSummary(const ListenerStats& st, const char* end) {
  std::cout << "summary: pose=" << st.n_pose << " odometry=" << st.n_odometry << " tuning=" << st.n_tuning
            << " first_seq=" << (st.have_seq ? st.first_seq : -1) << " last_seq=" << (st.have_seq ? st.last_seq : -1)
            << " gaps=" << st.gaps << " missing=" << st.missing << " out_of_order=" << st.out_of_order
            << " decode_errors=" << st.decode_errors << " dropped=" << st.dropped_frames
            << " skipped=" << st.skipped_frames << end << "\n";
  if (st.decode_errors > 0)
    std::cerr << "rgbdvo listen: warning: " << st.decode_errors << " malformed message(s) refused; the last: "
              << st.last_decode_error << "\n";
}

}  // namespace

static int listenCommand(const std::vector<std::string>& argv) {
  if (cli::wantsHelp(argv)) {
    std::cout << kHelp;
    return 0;
  }
  cli::Args a(argv, {"quiet"}, {"lcm", "config", "channels", "count", "duration"});
  if (!a.positional().empty()) throw cli::UsageError("unexpected argument '" + a.positional()[0] + "'");
  LcmChannels ch;
  std::string url = "udpm://239.255.76.67:7667?ttl=0";
  if (a.has("config")) {
    const RunConfig cfg = loadRunConfig(a.get("config"));
    if (!cfg.lcm_url.empty()) url = cfg.lcm_url;
    ch = LcmChannels{cfg.pose_channel, cfg.odometry_channel, cfg.tuning_channel};
  }
  url = a.get("lcm", url);
  if (url.rfind("memq://", 0) == 0)
    throw cli::UsageError("--lcm " + url + ": memq:// is in-process only, a separate `rgbdvo listen` would "
                          "never receive anything; use udpm://... or file://LOG?mode=r");
  if (a.has("channels")) applyChannels(a.get("channels"), ch);
  const long long count = a.getInt("count", 0, 0, std::numeric_limits<long long>::max());
  const double duration = a.getDouble("duration", 0);
  if (count < 0) throw cli::UsageError("--count = " + std::to_string(count) + ": expected >= 0");
  if (duration < 0) throw cli::UsageError("--duration = " + a.get("duration") + ": expected >= 0");
  const bool quiet = a.flag("quiet");

  std::atomic<bool> stop{false};
  SignalStopper stopper([&stop](int) { stop.store(true); });
  auto bus = LcmBus::open(url);
  LcmListener listener(bus, ch);
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto last_print = t0;
  ListenerStats prev;
  bool log_ended = false;
  if (!quiet)
    std::cout << "listening on " << url << " (" << ch.pose << ", " << ch.odometry << ", " << ch.tuning << ")\n"
              << std::flush;
  while (!stop.load()) {
    errno = 0;
    const int rc = listener.handle(100);
    const int err = errno;
    if (rc < 0) {
      if (bus->isLogReader()) {
        log_ended = true;
        break;
      }
      // A signal interrupts LCM's wait (select: EINTR, whatever SA_RESTART says): the stop
      // signal's watcher sets `stop` a moment later, and the loop ends with the summary. Any
      // other interruption is not an error either.
      if (err == EINTR || stop.load()) continue;
      throw std::runtime_error("LCM " + url + ": receive failed" + (err ? std::string(": ") + std::strerror(err) : ""));
    }
    const auto now = Clock::now();
    const double t_s = std::chrono::duration<double>(now - t0).count();
    const ListenerStats st = listener.stats();
    if (now - last_print >= std::chrono::seconds(1)) {
      if (!quiet) std::cout << secondLine(t_s, st, prev, std::chrono::duration<double>(now - last_print).count()) << "\n" << std::flush;
      prev = st;
      last_print = now;
    }
    if (count > 0 && st.n_odometry >= static_cast<uint64_t>(count)) break;
    if (duration > 0 && t_s >= duration) break;
  }
  printListenSummary(listener.stats(), log_ended ? " end=log" : stop.load() ? " end=signal" : " end=limit");
  return 0;
}

static const bool kReg = cli::registerCommand("listen", "subscribe to rgbdvo LCM channels; a line per second", listenCommand);
#endif
