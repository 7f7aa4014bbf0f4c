#include "tools/app/sinks.hpp"

#include "core/text.hpp"
#include "tools/app/log.hpp"

#ifdef RGBDVO_HAVE_LCM
#include "lcm/bus.hpp"
#endif

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

// ------------------------------------------------------------------------------ TrajectorySink

TrajectorySink::TrajectorySink(const std::string& path, const std::string& write_to) : writer_(path, write_to) {}

void TrajectorySink::onFrame(const FrameResult& r, const RunCounters&) {
  if (r.status == VoStatus::kBadFrame) return;
  writer_.write(r.utime, r.T_world_cur);
}

void TrajectorySink::flush() { writer_.flush(); }

// -------------------------------------------------------------------------------- StatsCsvSink

std::string StatsCsvSink::header() {
  return "seq,utime,status,reason,n_detected,n_with_depth,n_matched,n_loop1,n_loop2,"
         "d_e1_used_m,d_e2_used_m,raises1,raises2,residual_rms_m,reference_reset,ref_seq,is_keyframe,params_version,map_anchors,"
         "ref_cur_tx,ref_cur_ty,ref_cur_tz,ref_cur_qx,ref_cur_qy,ref_cur_qz,ref_cur_qw,"
         "world_cur_tx,world_cur_ty,world_cur_tz,world_cur_qx,world_cur_qy,world_cur_qz,world_cur_qw,"
         "t_detect_ms,t_depth_ms,t_match_ms,t_ransac1_ms,t_ransac2_ms,t_refine_ms,t_total_ms,"
         "captured,processed,dropped,skipped,"
         "cov_valid,sigma_tx_m,sigma_ty_m,sigma_tz_m,sigma_rx_rad,sigma_ry_rad,sigma_rz_rad";
}

StatsCsvSink::StatsCsvSink(const std::string& path, const std::string& write_to) : out_(path, "stats file", write_to) { out_.writeLine(header()); }

namespace {
// CSV field: quoted when it holds a comma, quote or newline.
std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) {
    if (ch == '"') q += '"';
    q += ch == '\n' ? ' ' : ch;
  }
  return q + "\"";
}
void poseFields(std::ostringstream& os, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.rotation());
  const Eigen::Vector3d t = T.translation();
  os << ',' << t.x() << ',' << t.y() << ',' << t.z() << ',' << q.x() << ',' << q.y() << ',' << q.z() << ',' << q.w();
}
}  // namespace

void StatsCsvSink::onFrame(const FrameResult& r, const RunCounters& c) {
  std::ostringstream os;
  os << std::setprecision(9);
  os << r.seq << ',' << r.utime << ',' << toString(r.status) << ',' << csvField(r.reason) << ',' << r.n_detected
     << ',' << r.n_with_depth << ',' << r.n_matched << ',' << r.n_loop1 << ',' << r.n_loop2 << ',' << r.d_e1_used_m
     << ',' << r.d_e2_used_m << ',' << r.raises1 << ',' << r.raises2 << ',' << r.residual_rms_m << ','
     << (r.reference_reset ? 1 : 0) << ',' << r.ref_seq << ',' << (r.is_keyframe ? 1 : 0) << ',' << r.params_version << ',' << r.map_anchors;
  poseFields(os, r.T_ref_cur);
  poseFields(os, r.T_world_cur);
  os << std::setprecision(6);
  os << ',' << r.times.detect << ',' << r.times.depth << ',' << r.times.match << ',' << r.times.ransac1 << ','
     << r.times.ransac2 << ',' << r.times.refine << ',' << r.times.total;
  os << ',' << c.captured << ',' << c.processed << ',' << c.dropped << ',' << c.skipped;
  // Square roots of the diagonal of cov_ref_cur (camera frame, [t; rot]); empty when unset.
  os << ',' << (r.cov_valid ? 1 : 0) << std::setprecision(4);
  for (int i = 0; i < 6; ++i) {
    os << ',';
    if (r.cov_valid) os << std::sqrt(std::max(r.cov_ref_cur(i, i), 0.0));
  }
  out_.writeLine(os.str());
  ++rows_;
}

void StatsCsvSink::onTuningEvent(const TuningEvent& e) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "# tuning %s job=%lld trigger=%llu window=%llu..%llu evaluations=%d fitness=%g->%g version=%d ",
                toString(e.kind), static_cast<long long>(e.job_id), static_cast<unsigned long long>(e.trigger_seq),
                static_cast<unsigned long long>(e.window_first_seq), static_cast<unsigned long long>(e.window_last_seq),
                e.evaluations, e.fitness_before, e.fitness_after, e.params_version);
  out_.writeLine(buf + escapeForMessage(e.message, 1000));
}

void StatsCsvSink::onWarning(const std::string& message) { out_.writeLine("# warning " + escapeForMessage(message, 1000)); }

void StatsCsvSink::flush() { out_.flush(); }

// ------------------------------------------------------------------------------------- LogSink

void LogSink::emit(int level, const std::string& message) {
  const auto l = static_cast<log::Level>(level);
  if (!log::enabled(l)) return;
  log::console(os_, log::format(l, message));
  log::fileOnly(l, message);
}

void LogSink::onTuningEvent(const TuningEvent& e) {
  std::ostringstream m;
  m << "tuning " << toString(e.kind) << " job " << e.job_id << " (trigger frame " << e.trigger_seq
      << ", window " << e.window_first_seq << ".." << e.window_last_seq << ", " << e.evaluations
      << " evaluations, fitness " << e.fitness_before << " -> " << e.fitness_after << ")"
      << (e.message.empty() ? "" : ": " + escapeForMessage(e.message, 400));
  emit(static_cast<int>(log::Level::kInfo), m.str());
}

void LogSink::onWarning(const std::string& message) {
  ++warnings_;
  if (warnings_ <= max_lines_) {
    emit(static_cast<int>(log::Level::kWarning), escapeForMessage(message, 400));
    if (warnings_ == max_lines_) emit(static_cast<int>(log::Level::kWarning), "further warnings are only counted");
  }
}

void LogSink::flush() {
  if (warnings_ > max_lines_) emit(static_cast<int>(log::Level::kWarning), std::to_string(warnings_) + " warnings in all");
  log::console(os_, "");
}

// -------------------------------------------------------------------------------- ProgressSink

void ProgressSink::onStart(const std::string& source, const CameraIntrinsics&) {
  t0_ = last_ = std::chrono::steady_clock::now();
  log::console(os_, "rgbdvo: " + source + "\n");
}

std::string ProgressSink::text(uint64_t done, int64_t total, double elapsed_s) {
  std::ostringstream os;
  os << "frame " << done;
  if (total >= 0) {
    os << "/" << total;
    if (total > 0) os << " (" << std::min<uint64_t>(100, done * 100 / static_cast<uint64_t>(total)) << " %)";
  }
  const double fps = elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0;
  os << std::fixed << std::setprecision(1) << "  " << fps << " fps";
  if (total >= 0 && fps > 0) {
    const double left = std::max(0.0, static_cast<double>(total) - static_cast<double>(done)) / fps;
    const long s = std::lround(left);
    os << "  ETA " << s / 60 << ":" << std::setw(2) << std::setfill('0') << s % 60;
  }
  return os.str();
}

void ProgressSink::onFrame(const FrameResult& r, const RunCounters& c) {
  (r.status == VoStatus::kSuccess || r.status == VoStatus::kFirstFrame ? n_ok_ : n_failed_)++;
  const auto now = std::chrono::steady_clock::now();
  if (printed_ && now - last_ < std::chrono::milliseconds(terminal_ ? 200 : 2000)) return;
  last_ = now;
  printed_ = true;
  const double s = std::chrono::duration<double>(now - t0_).count();
  // Frames done = everything the source handed out so far (processed, dropped, skipped), so the
  // ETA of a paced replay that drops frames still ends at the source's last frame.
  const uint64_t done = c.processed + c.dropped + c.skipped;
  std::ostringstream os;
  os << (terminal_ ? "\r" : "") << text(done, total_, s) << std::fixed << std::setprecision(1) << "  ok " << n_ok_
     << "  failed " << n_failed_ << "  dropped " << c.dropped << "  skipped " << c.skipped << "  " << r.times.total
     << " ms" << (terminal_ ? "   " : "\n");
  log::console(os_, os.str());
}

void ProgressSink::flush() {
  if (printed_ && terminal_) log::console(os_, "\n");
  printed_ = false;
}

// ------------------------------------------------------------------------- TrajectoryCollector

void TrajectoryCollector::onFrame(const FrameResult& r, const RunCounters&) {
  if (r.status == VoStatus::kBadFrame) return;
  StampedPose p;
  p.t_s = 1e-6 * static_cast<double>(r.utime);
  p.T_world_cam = r.T_world_cur;
  traj_.push_back(p);
}

// ------------------------------------------------------------------------------------- LcmSink

#ifdef RGBDVO_HAVE_LCM
LcmSink::LcmSink(std::shared_ptr<LcmPublisher> publisher, double flush_timeout_s)
    : pub_(std::move(publisher)), flush_timeout_s_(flush_timeout_s) {
  if (!pub_) throw std::invalid_argument("LcmSink: null publisher");
}

// A failed write of a file:// log ends the run (the sender thread found it; the next frame or
// the final flush reports it).
void LcmSink::onFrame(const FrameResult& r, const RunCounters& c) {
  if (std::string e = pub_->writeError(); !e.empty()) throw std::runtime_error(e);
  pub_->publishFrame(r, c.dropped, c.skipped);
}

void LcmSink::onTuningEvent(const TuningEvent& e) { pub_->publishTuning(e); }

void LcmSink::flush() {
  pub_->flush(flush_timeout_s_);
  if (std::string e = pub_->writeError(); !e.empty()) throw std::runtime_error(e);
}
#endif

}  // namespace rgbdvo
