#include "lcm/bus.hpp"
#include "core/robust_motion.hpp"
#include "lcm/wire_check.hpp"

#include "rgbdvo/version.hpp"

#include "rgbdvo/info_t.hpp"
#include "rgbdvo/odometry_t.hpp"
#include "rgbdvo/pose_t.hpp"
#include "rgbdvo/tuning_event_t.hpp"

#include <lcm/lcm-cpp.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <chrono>
#include <condition_variable>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fcntl.h>
#include <mutex>
#include <thread>
#include <unistd.h>

namespace rgbdvo {

namespace {

// LCM reports why a URL failed only on stderr (and sometimes with a garbage address). We capture
// that text while constructing, so the one-line error can say what is missing.
class StderrCapture {
 public:
  StderrCapture() {
    std::fflush(stderr);
    if (::pipe(fds_) != 0) return;
    // Non-blocking write end: a chatty library can lose text but never hang us.
    ::fcntl(fds_[1], F_SETFL, ::fcntl(fds_[1], F_GETFL) | O_NONBLOCK);
    ::fcntl(fds_[0], F_SETFL, ::fcntl(fds_[0], F_GETFL) | O_NONBLOCK);
    saved_ = ::dup(2);
    ::dup2(fds_[1], 2);
    ::close(fds_[1]);
    active_ = true;
  }
  std::string finish() {
    if (!active_) return {};
    std::fflush(stderr);
    ::dup2(saved_, 2);
    ::close(saved_);
    std::string out;
    char buf[4096];
    ssize_t n;
    while ((n = ::read(fds_[0], buf, sizeof buf)) > 0) out.append(buf, static_cast<size_t>(n));
    ::close(fds_[0]);
    active_ = false;
    return out;
  }
  ~StderrCapture() { finish(); }

 private:
  int fds_[2] = {-1, -1};
  int saved_ = -1;
  bool active_ = false;
};

bool contains(const std::string& s, const char* what) { return s.find(what) != std::string::npos; }

// First non-empty line of LCM's chatter containing `key` (or the first non-empty line).
std::string chatterLine(const std::string& text, const char* key = nullptr) {
  std::string first;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (line.rfind("Error: ", 0) == 0) line = line.substr(7);
    if (first.empty()) first = line;
    if (key && contains(line, key)) return line;
  }
  return first;
}

std::string diagnose(const std::string& url, const std::string& provider, const std::string& rest,
                     const std::string& chatter) {
  const std::string head = "LCM " + url + ": ";
  if (provider == "udpm") {
    if (contains(chatter, "Bad multicast"))
      return head + chatterLine(chatter, "Bad multicast") +
             " (expected udpm://ADDR:PORT?ttl=N with ADDR in 224.0.0.0/4 and PORT in 1..65535)";
    if (contains(chatter, "route") || contains(chatter, "unreachable"))
      return head + "no multicast route to the group; udpm needs one, e.g. inside a private "
                    "namespace: ip link set lo up && ip route add 224.0.0.0/4 dev lo "
                    "(or use memq:// in-process, file://PATH?mode=w to record a log)";
    return head + "udpm could not be opened" + (chatter.empty() ? "" : ": " + chatterLine(chatter));
  }
  if (provider == "file") {
    const bool reading = contains(rest, "mode=r") && !contains(rest, "mode=w");
    std::string path = rest.substr(0, rest.find('?'));
    return head + "cannot open log file '" + path + "' for " + (reading ? "reading" : "writing") +
           (chatter.empty() ? "" : " (" + chatterLine(chatter) + ")");
  }
  if (provider == "tcpq")
    return head + "cannot connect to an lcm tcpq server at '" + rest.substr(0, rest.find('?')) +
           "' (start one, or use memq:// / file://PATH?mode=w)";
  return head + (chatter.empty() ? "LCM is not good()" : chatterLine(chatter));
}

void quatWxyz(const Eigen::Matrix3d& R, double out[4]) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // one canonical sign: w >= 0
  out[0] = q.w();
  out[1] = q.x();
  out[2] = q.y();
  out[3] = q.z();
}

}  // namespace

// ------------------------------------------------------------------------------------- LcmBus

std::shared_ptr<LcmBus> LcmBus::open(const std::string& url) {
  if (url.empty())
    throw LcmError("LCM URL is empty: expected memq://, udpm://ADDR:PORT?ttl=N, "
                   "file://PATH?mode=w|r or tcpq://HOST:PORT (LCM would fall back to its "
                   "default multicast group on the real network)");
  const size_t sep = url.find("://");
  if (sep == std::string::npos || sep == 0)
    throw LcmError("LCM URL '" + url + "': expected PROVIDER://NETWORK?OPTIONS, e.g. memq://, "
                   "udpm://239.255.76.67:7667?ttl=0, file:///tmp/run.lcmlog?mode=w");
  const std::string provider = url.substr(0, sep), rest = url.substr(sep + 3);
  if (provider != "memq" && provider != "udpm" && provider != "file" && provider != "tcpq")
    throw LcmError("LCM URL '" + url + "': unknown provider '" + provider +
                   "' (expected memq, udpm, file or tcpq)");
  if (provider == "file" && rest.substr(0, rest.find('?')).empty())
    throw LcmError("LCM URL '" + url + "': file:// needs a path, e.g. file:///tmp/run.lcmlog?mode=w");

  std::shared_ptr<LcmBus> bus(new LcmBus());
  bus->url_ = url;
  bus->provider_ = provider;
  bus->log_reader_ = provider == "file" && !contains(rest, "mode=w") && !contains(rest, "mode=a");
  if (provider == "file" && contains(rest, "mode=w")) {
    bus->log_writer_ = true;
    bus->log_path_ = rest.substr(0, rest.find('?'));
    errno = 0;
    bus->log_file_ = std::fopen(bus->log_path_.c_str(), "wb");
    if (!bus->log_file_)
      throw LcmError("LCM " + url + ": cannot open log file '" + bus->log_path_ + "' for writing (" +
                     std::strerror(errno ? errno : EIO) + ")");
    return bus;
  }
  std::string chatter;
  {
    StderrCapture capture;
    bus->lcm_ = std::make_unique<lcm::LCM>(url);
    chatter = capture.finish();
  }
  // tcpq reports good() even when the server refused the connection (it retries on publish and
  // loses messages meanwhile): treat its "Unable to connect" as a failure.
  const bool tcpq_refused = provider == "tcpq" && contains(chatter, "Unable to connect");
  if (!bus->lcm_->good() || tcpq_refused) throw LcmError(diagnose(url, provider, rest, chatter));
  return bus;
}

LcmBus::~LcmBus() { closeLog(); }

lcm::LCM& LcmBus::lcm() {
  if (!lcm_) throw std::logic_error("LCM " + url_ + ": a log being written has no lcm::LCM instance (nothing to subscribe to)");
  return *lcm_;
}

int LcmBus::handle(int timeout_ms) {
  std::lock_guard<std::recursive_mutex> lk(dispatch_mu_);
  return lcm().handleTimeout(timeout_ms);
}

namespace {
void putBigEndian(std::string& out, uint64_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
}  // namespace

std::string LcmBus::writeLogEvent(const std::string& channel, const void* data, size_t size) {
  if (!log_file_) return log_error_.empty() ? "LCM " + url_ + ": not a log being written" : log_error_;
  // An LCM log event (lcm/eventlog.c's format): magic 0xEDA1DA01, eventnum, timestamp in us
  // since the epoch, channel length, data length (big endian), then channel and data.
  std::string ev;
  ev.reserve(28 + channel.size() + size);
  putBigEndian(ev, 0xEDA1DA01u, 4);
  putBigEndian(ev, static_cast<uint64_t>(log_events_), 8);
  putBigEndian(ev, static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                             std::chrono::system_clock::now().time_since_epoch()).count()), 8);
  putBigEndian(ev, channel.size(), 4);
  putBigEndian(ev, size, 4);
  ev += channel;
  ev.append(static_cast<const char*>(data), size);
  errno = 0;
  if (std::fwrite(ev.data(), 1, ev.size(), log_file_) != ev.size() || std::fflush(log_file_) != 0) {
    log_error_ = "LCM log '" + log_path_ + "': write failed: " + std::strerror(errno ? errno : EIO);
    std::fclose(log_file_);
    log_file_ = nullptr;
    // Cut the torn event so that the log holds whole events only (a regular file).
    if (::truncate(log_path_.c_str(), static_cast<off_t>(log_bytes_)) != 0) {
      // /dev/full and the like: nothing to cut.
    }
    return log_error_;
  }
  log_bytes_ += static_cast<int64_t>(ev.size());
  ++log_events_;
  return {};
}

std::string LcmBus::closeLog() {
  if (!log_file_) return log_error_;
  errno = 0;
  const bool flushed = std::fflush(log_file_) == 0;
  const int err = errno;
  errno = 0;
  const bool closed = std::fclose(log_file_) == 0;
  log_file_ = nullptr;
  if (!flushed || !closed)
    log_error_ = "LCM log '" + log_path_ + "': close failed: " + std::strerror(!flushed ? err : (errno ? errno : EIO));
  return log_error_;
}

// -------------------------------------------------------------------------------- LcmPublisher

struct LcmPublisher::Impl {
  struct Item {
    bool is_frame = true;
    bool is_info = false;  // with is_frame false: info_t, else tuning_event_t
    rgbdvo::pose_t pose{};
    rgbdvo::odometry_t odom{};
    rgbdvo::tuning_event_t tuning{};
    rgbdvo::info_t info{};
  };

  std::shared_ptr<LcmBus> bus;
  LcmChannels channels;
  size_t capacity = 0;  // messages
  std::chrono::microseconds poll{2000};  // the sender's own wake-up period
  std::atomic<size_t> queued_hint{0};
  size_t queued_messages_hint() const { return queued_hint.load(std::memory_order_relaxed); }
  std::mutex mu;
  std::condition_variable cv, drained_cv;
  std::deque<Item> queue;
  size_t queued_messages = 0;
  bool in_flight = false;
  bool stop = false;
  PublisherStats stats;
  int last_errno = 0;       // errno of the last failed publish (sender thread only)
  std::string write_error;  // first failed write of a log being written
  // Publishing state for the state callback: failing from the first error until a message goes
  // out again (then "recovered"), so a lost network is logged at once, not only counted.
  bool failing = false;
  std::function<void(const std::string&)> on_state;  // set before the first message
  // Finite-difference state for pose_t.vel / rotation_rate (caller thread only).
  bool have_prev = false;
  int64_t prev_utime = 0;
  Eigen::Isometry3d prev_T_local_body = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_body_cam = opticalToBody();
  bool host_utime = false;  // stamp with FrameResult::host_utime (setHostUtime)
  std::thread thread;

  bool push(Item&& it, size_t n_messages) {
    {
      std::lock_guard<std::mutex> lk(mu);
      if (queued_messages + n_messages > capacity) {
        stats.dropped_full += n_messages;
        return false;
      }
      queue.push_back(std::move(it));
      queued_messages += n_messages;
      queued_hint.store(queued_messages, std::memory_order_relaxed);
      stats.queued += n_messages;
    }
    // No notify per message: waking the sender from the VO thread let the woken thread preempt
    // the VO on a loaded machine (bench_runtime: 13 ms at p99 instead of 0.02 ms). The sender
    // wakes itself every `poll`; only a half-full queue (a burst) is worth a wake-up.
    if (queued_messages_hint() * 2 > capacity) cv.notify_one();
    return true;
  }

  /// Hands one message to LCM, or writes it to the log (a log writer bus). 0 on success.
  template <class Msg>
  int send(const std::string& channel, const Msg& msg) {
    if (!bus->isLogWriter()) {
      errno = 0;
      const int rc = bus->lcm().publish(channel, &msg);
      if (rc != 0) last_errno = errno;
      return rc;
    }
    const int n = msg.getEncodedSize();
    std::vector<uint8_t> buf(static_cast<size_t>(std::max(n, 0)));
    if (n < 0 || msg.encode(buf.data(), 0, n) != n) return -1;
    const std::string err = bus->writeLogEvent(channel, buf.data(), buf.size());
    if (err.empty()) return 0;
    std::lock_guard<std::mutex> lk(mu);
    if (write_error.empty()) write_error = err;
    return -1;
  }

  void loop() {
    std::unique_lock<std::mutex> lk(mu);
    for (;;) {
      cv.wait_for(lk, poll, [&] { return stop || !queue.empty(); });
      if (!stop && queue.empty()) continue;
      if (queue.empty()) break;  // stop requested and drained
      Item it = std::move(queue.front());
      queue.pop_front();
      in_flight = true;
      lk.unlock();
      uint64_t ok = 0, err = 0;
      if (it.is_frame) {
        (send(channels.pose, it.pose) == 0 ? ok : err)++;
        (send(channels.odometry, it.odom) == 0 ? ok : err)++;
      } else if (it.is_info) {
        (send(channels.info, it.info) == 0 ? ok : err)++;
      } else {
        (send(channels.tuning, it.tuning) == 0 ? ok : err)++;
      }
      lk.lock();
      queued_messages -= it.is_frame ? 2 : 1;
      queued_hint.store(queued_messages, std::memory_order_relaxed);
      stats.published += ok;
      stats.publish_errors += err;
      // A change of state is reported with the totals so far (the callback runs unlocked).
      std::string change;
      if (err > 0 && !failing) {
        change = "LCM " + bus->url() + ": publishing failed" +
                 (last_errno ? std::string(" (") + std::strerror(last_errno) + ")" : std::string()) + " on channel " +
                 (it.is_frame ? channels.pose : it.is_info ? channels.info : channels.tuning) + "; " +
                 std::to_string(stats.publish_errors) + " publish errors so far";
        failing = true;
      } else if (err == 0 && ok > 0 && failing) {
        change = "LCM " + bus->url() + ": publishing recovered after " + std::to_string(stats.publish_errors) + " publish errors";
        failing = false;
      }
      if (!change.empty() && on_state) {
        lk.unlock();
        on_state(change);
        lk.lock();
      }
      in_flight = false;
      if (queue.empty()) drained_cv.notify_all();
    }
    in_flight = false;
    drained_cv.notify_all();
  }
};

LcmPublisher::LcmPublisher(std::shared_ptr<LcmBus> bus, LcmChannels channels, size_t capacity, double poll_ms)
    : impl_(std::make_unique<Impl>()) {
  if (!(poll_ms > 0 && poll_ms <= 1000))
    throw std::invalid_argument("LcmPublisher: poll_ms = " + std::to_string(poll_ms) + ": must be in (0, 1000]");
  impl_->poll = std::chrono::microseconds(static_cast<int64_t>(poll_ms * 1000));
  if (!bus) throw std::invalid_argument("LcmPublisher: null bus");
  if (channels.pose.empty() || channels.odometry.empty() || channels.tuning.empty() || channels.info.empty())
    throw std::invalid_argument("LcmPublisher: channel names must not be empty");
  impl_->bus = std::move(bus);
  impl_->channels = std::move(channels);
  impl_->capacity = std::max<size_t>(2, capacity);
  impl_->thread = std::thread([this] { impl_->loop(); });
}

LcmPublisher::~LcmPublisher() {
  flush(2.0);
  {
    std::lock_guard<std::mutex> lk(impl_->mu);
    impl_->stop = true;
  }
  impl_->cv.notify_all();
  if (impl_->thread.joinable()) impl_->thread.join();
}



const LcmChannels& LcmPublisher::channels() const { return impl_->channels; }
void LcmPublisher::setBodyFrame(const Eigen::Isometry3d& T_body_camera) { impl_->T_body_cam = T_body_camera; }
void LcmPublisher::setHostUtime(bool host) { impl_->host_utime = host; }
const Eigen::Isometry3d& LcmPublisher::bodyFrame() const { return impl_->T_body_cam; }
const std::shared_ptr<LcmBus>& LcmPublisher::bus() const { return impl_->bus; }

bool LcmPublisher::publishFrame(const FrameResult& r, uint64_t dropped_frames, uint64_t skipped_frames) {
  static_assert(static_cast<int>(VoStatus::kSuccess) == rgbdvo::odometry_t::STATUS_SUCCESS &&
                    static_cast<int>(VoStatus::kFirstFrame) == rgbdvo::odometry_t::STATUS_FIRST_FRAME &&
                    static_cast<int>(VoStatus::kInsufficientFeatures) == rgbdvo::odometry_t::STATUS_INSUFFICIENT_FEATURES &&
                    static_cast<int>(VoStatus::kInsufficientMatches) == rgbdvo::odometry_t::STATUS_INSUFFICIENT_MATCHES &&
                    static_cast<int>(VoStatus::kRansacFailed) == rgbdvo::odometry_t::STATUS_RANSAC_FAILED &&
                    static_cast<int>(VoStatus::kBadFrame) == rgbdvo::odometry_t::STATUS_BAD_FRAME &&
                    static_cast<int>(VoStatus::kRepeatedFrame) == rgbdvo::odometry_t::STATUS_REPEATED_FRAME,
                "odometry_t STATUS_* must equal rgbdvo::VoStatus");
  Impl& m = *impl_;
  Impl::Item it;
  it.is_frame = true;

  // bot_core.pose_t (libbot2's bot_core/pose_t.lcm): the body in the local frame; vel and
  // rotation_rate both expressed in the local frame, by finite difference against the previous
  // published pose. rotation_rate is the rotation vector of R_cur R_prev^T (the rotation in
  // local axes), not of R_prev^T R_cur (the same rotation in the previous body axes).
  rgbdvo::pose_t& p = it.pose;
  const Eigen::Isometry3d T = bodyPose(m.T_body_cam, r.T_world_cur);
  // The rates are differences over the capture clock (r.utime) either way: the host's receipt
  // time carries the transport's jitter.
  const int64_t stamp = m.host_utime && r.host_utime != 0 ? r.host_utime : r.utime;
  p.utime = stamp;
  for (int i = 0; i < 3; ++i) p.pos[i] = T.translation()[i];
  quatWxyz(T.rotation(), p.orientation);
  const double dt_s = m.have_prev ? 1e-6 * static_cast<double>(r.utime - m.prev_utime) : 0.0;
  if (dt_s > 0) {
    const Eigen::Vector3d v = (T.translation() - m.prev_T_local_body.translation()) / dt_s;
    const Eigen::AngleAxisd aa(T.rotation() * m.prev_T_local_body.rotation().transpose());
    const Eigen::Vector3d w = aa.axis() * aa.angle() / dt_s;
    for (int i = 0; i < 3; ++i) {
      p.vel[i] = v[i];
      p.rotation_rate[i] = w[i];
    }
  }
  m.have_prev = true;
  m.prev_utime = r.utime;
  m.prev_T_local_body = T;

  rgbdvo::odometry_t& o = it.odom;
  o.utime = stamp;
  o.device_utime = r.utime;
  o.seq = static_cast<int64_t>(r.seq);
  o.ref_seq = static_cast<int64_t>(r.ref_seq);
  o.status = static_cast<int8_t>(r.status);
  o.reference_reset = r.reference_reset;
  o.is_keyframe = r.is_keyframe;
  const Eigen::Isometry3d T_ref_cur = bodyPose(m.T_body_cam, r.T_ref_cur);
  for (int i = 0; i < 3; ++i) o.translation[i] = T_ref_cur.translation()[i];
  quatWxyz(T_ref_cur.rotation(), o.orientation);
  o.n_detected = r.n_detected;
  o.n_with_depth = r.n_with_depth;
  o.n_matched = r.n_matched;
  o.n_loop1 = r.n_loop1;
  o.n_loop2 = r.n_loop2;
  o.residual_rms_m = r.residual_rms_m;
  o.d_e1_used_m = r.d_e1_used_m;
  o.d_e2_used_m = r.d_e2_used_m;
  o.raises1 = static_cast<int16_t>(r.raises1);
  o.raises2 = static_cast<int16_t>(r.raises2);
  o.t_detect_ms = static_cast<float>(r.times.detect);
  o.t_depth_ms = static_cast<float>(r.times.depth);
  o.t_match_ms = static_cast<float>(r.times.match);
  o.t_ransac1_ms = static_cast<float>(r.times.ransac1);
  o.t_ransac2_ms = static_cast<float>(r.times.ransac2);
  o.t_refine_ms = static_cast<float>(r.times.refine);
  o.t_total_ms = static_cast<float>(r.times.total);
  o.dropped_frames = static_cast<int64_t>(dropped_frames);
  o.skipped_frames = static_cast<int64_t>(skipped_frames);
  o.params_version = r.params_version;
  o.covariance_valid = r.cov_valid;
  const Eigen::Matrix<double, 6, 6> cov = r.cov_valid ? conjugateCovariance(r.cov_ref_cur, m.T_body_cam) : Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < 36; ++i) o.covariance[i] = cov(i / 6, i % 6);
  return m.push(std::move(it), 2);
}

bool LcmPublisher::publishTuning(const TuningEvent& e) {
  Impl::Item it;
  it.is_frame = false;
  rgbdvo::tuning_event_t& t = it.tuning;
  t.utime = e.utime;
  t.kind = static_cast<int8_t>(e.kind);
  t.job_id = e.job_id;
  t.trigger_seq = static_cast<int64_t>(e.trigger_seq);
  t.window_first_seq = static_cast<int64_t>(e.window_first_seq);
  t.window_last_seq = static_cast<int64_t>(e.window_last_seq);
  t.evaluations = e.evaluations;
  t.duration_ms = e.duration_ms;
  for (int i = 0; i < 5; ++i) {
    t.theta_old[i] = e.theta_old[i];
    t.theta_new[i] = e.theta_new[i];
  }
  const size_t n = std::min({e.extra_names.size(), e.extra_old.size(), e.extra_new.size(), size_t{32767}});
  t.n_extra = static_cast<int16_t>(n);
  t.extra_names.assign(e.extra_names.begin(), e.extra_names.begin() + static_cast<long>(n));
  t.extra_old.assign(e.extra_old.begin(), e.extra_old.begin() + static_cast<long>(n));
  t.extra_new.assign(e.extra_new.begin(), e.extra_new.begin() + static_cast<long>(n));
  t.fitness_before = e.fitness_before;
  t.fitness_after = e.fitness_after;
  t.params_version = e.params_version;
  t.message = e.message;
  return impl_->push(std::move(it), 1);
}

bool LcmPublisher::publishInfo(const std::string& source, const std::string& params) {
  Impl::Item it;
  it.is_frame = false;
  it.is_info = true;
  rgbdvo::info_t& m = it.info;
  m.utime = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  m.version = kVersion;
  m.source = source;
  m.params = params;
  const Eigen::Isometry3d& T = impl_->T_body_cam;
  for (int i = 0; i < 3; ++i) m.body_camera_translation[i] = T.translation()[i];
  quatWxyz(T.rotation(), m.body_camera_orientation);
  m.frames = "pose_t: body (x forward, y left, z up) in the local frame (the body frame at the first frame), "
             "vel and rotation_rate in the local frame (as bot_core); odometry_t: the body's relative motion; "
             "T_local_body = T_body_camera * T_world_cam * T_body_camera^-1";
  return impl_->push(std::move(it), 1);
}

bool LcmPublisher::flush(double timeout_s) {
  std::unique_lock<std::mutex> lk(impl_->mu);
  impl_->cv.notify_one();  // do not wait for the sender's next poll
  return impl_->drained_cv.wait_for(lk, std::chrono::duration<double>(timeout_s),
                                    [&] { return impl_->queue.empty() && !impl_->in_flight; });
}

void LcmPublisher::onStateChange(std::function<void(const std::string&)> cb) {
  std::lock_guard<std::mutex> lk(impl_->mu);
  impl_->on_state = std::move(cb);
}

std::string LcmPublisher::writeError() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->write_error;
}

PublisherStats LcmPublisher::stats() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->stats;
}

// --------------------------------------------------------------------------------- LcmListener

struct LcmListener::Impl {
  std::shared_ptr<LcmBus> bus;
  LcmChannels channels;
  bool keep_history = false;
  mutable std::mutex mu;
  ListenerStats st;
  std::vector<int64_t> seqs, odo_utimes, pose_utimes;
  std::vector<lcm::Subscription*> subs;

  template <class Msg>
  bool decode(const lcm::ReceiveBuffer* rbuf, Msg& msg) {
    // The bytes are walked before lcm-gen's decode sees them (lcm/wire_check.hpp): its string
    // and array lengths are trusted as read, and a negative one is undefined behaviour or an
    // exception inside this LCM callback. A message that fails the walk is counted, never decoded.
    const lcmwire::WireCheck c = lcmwire::decodeChecked(rbuf->data, rbuf->data_size, msg);
    if (!c.ok) {
      std::lock_guard<std::mutex> lk(mu);
      ++st.decode_errors;
      st.last_decode_error = c.why;
      return false;
    }
    return true;
  }

  void onPose(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    rgbdvo::pose_t m{};
    if (!decode(rbuf, m)) return;
    std::lock_guard<std::mutex> lk(mu);
    ++st.n_pose;
    st.have_pose = true;
    st.pose_utime = m.utime;
    for (int i = 0; i < 3; ++i) st.pos[i] = m.pos[i];
    for (int i = 0; i < 4; ++i) st.orientation[i] = m.orientation[i];
    if (keep_history) pose_utimes.push_back(m.utime);
  }

  void onOdometry(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    rgbdvo::odometry_t m{};
    if (!decode(rbuf, m)) return;
    std::lock_guard<std::mutex> lk(mu);
    ++st.n_odometry;
    if (!st.have_seq) {
      st.have_seq = true;
      st.first_seq = m.seq;
    } else if (m.seq <= st.last_seq) {
      ++st.out_of_order;
    } else if (m.seq > st.last_seq + 1) {
      ++st.gaps;
      st.missing += static_cast<uint64_t>(m.seq - st.last_seq - 1);
    }
    if (m.seq > st.last_seq || st.n_odometry == 1) st.last_seq = m.seq;
    st.odo_utime = m.utime;
    st.status = m.status;
    st.n_loop2 = m.n_loop2;
    st.dropped_frames = m.dropped_frames;
    st.skipped_frames = m.skipped_frames;
    st.params_version = m.params_version;
    st.t_total_ms = m.t_total_ms;
    st.covariance_valid = m.covariance_valid;
    st.sigma_t_m = m.covariance_valid ? std::sqrt(std::max(0.0, (m.covariance[0] + m.covariance[7] + m.covariance[14]) / 3)) : 0.0;
    if (keep_history) {
      seqs.push_back(m.seq);
      odo_utimes.push_back(m.utime);
    }
  }

  void onTuning(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    rgbdvo::tuning_event_t m{};
    if (!decode(rbuf, m)) return;
    std::lock_guard<std::mutex> lk(mu);
    ++st.n_tuning;
    st.have_tuning = true;
    st.tuning_kind = m.kind;
    st.tuning_job = m.job_id;
    st.tuning_evaluations = m.evaluations;
    st.tuning_fitness_after = m.fitness_after;
    st.tuning_message = m.message;
  }
};

LcmListener::LcmListener(std::shared_ptr<LcmBus> bus, LcmChannels channels, bool keep_history)
    : impl_(std::make_unique<Impl>()) {
  if (!bus) throw std::invalid_argument("LcmListener: null bus");
  impl_->bus = std::move(bus);
  impl_->channels = std::move(channels);
  impl_->keep_history = keep_history;
  lcm::LCM& l = impl_->bus->lcm();
  // Exact channel names: LCM subscribes by regex, so escape nothing fancy; our names are
  // UPPER_SNAKE. Anchor them so RGBDVO_POSE does not also match RGBDVO_POSE_2.
  auto anchored = [](const std::string& c) { return "^" + c + "$"; };
  std::lock_guard<std::recursive_mutex> lk(impl_->bus->dispatchMutex());
  impl_->subs.push_back(l.subscribe(anchored(impl_->channels.pose), &Impl::onPose, impl_.get()));
  impl_->subs.push_back(l.subscribe(anchored(impl_->channels.odometry), &Impl::onOdometry, impl_.get()));
  impl_->subs.push_back(l.subscribe(anchored(impl_->channels.tuning), &Impl::onTuning, impl_.get()));
}

LcmListener::~LcmListener() {
  // Waits for a dispatch in flight on another thread (see LcmBus::handle).
  std::lock_guard<std::recursive_mutex> lk(impl_->bus->dispatchMutex());
  for (lcm::Subscription* s : impl_->subs) impl_->bus->lcm().unsubscribe(s);
}

int LcmListener::handle(int timeout_ms) { return impl_->bus->handle(timeout_ms); }

ListenerStats LcmListener::stats() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->st;
}
std::vector<int64_t> LcmListener::odometrySeqs() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->seqs;
}
std::vector<int64_t> LcmListener::odometryUtimes() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->odo_utimes;
}
std::vector<int64_t> LcmListener::poseUtimes() const {
  std::lock_guard<std::mutex> lk(impl_->mu);
  return impl_->pose_utimes;
}

const char* LcmListener::statusName(int status) {
  switch (status) {
    case rgbdvo::odometry_t::STATUS_SUCCESS: return "SUCCESS";
    case rgbdvo::odometry_t::STATUS_FIRST_FRAME: return "FIRST_FRAME";
    case rgbdvo::odometry_t::STATUS_INSUFFICIENT_FEATURES: return "INSUFFICIENT_FEATURES";
    case rgbdvo::odometry_t::STATUS_INSUFFICIENT_MATCHES: return "INSUFFICIENT_MATCHES";
    case rgbdvo::odometry_t::STATUS_RANSAC_FAILED: return "RANSAC_FAILED";
    case rgbdvo::odometry_t::STATUS_BAD_FRAME: return "BAD_FRAME";
  }
  return "UNKNOWN";
}

const char* LcmListener::tuningKindName(int kind) {
  switch (kind) {
    case rgbdvo::tuning_event_t::KIND_STARTED: return "STARTED";
    case rgbdvo::tuning_event_t::KIND_NEW_BEST: return "NEW_BEST";
    case rgbdvo::tuning_event_t::KIND_FINISHED: return "FINISHED";
    case rgbdvo::tuning_event_t::KIND_ABORTED: return "ABORTED";
  }
  return "UNKNOWN";
}

}  // namespace rgbdvo
