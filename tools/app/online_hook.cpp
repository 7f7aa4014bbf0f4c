#include "tools/app/online_hook.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>

namespace rgbdvo {

std::shared_ptr<OnlineTuner> attachOnlineTuner(Runtime& rt, const VoParams& offline_best, const OnlineTunerOptions& options) {
  auto tuner = std::make_shared<OnlineTuner>(
      rt.camera(), offline_best, options, [&rt](std::shared_ptr<const VoParams> p) { return rt.setPendingParams(std::move(p)); },
      [&rt](TuningEvent e) { rt.postTuningEvent(std::move(e)); });
  OnlineTuner* t = tuner.get();
  // Hooks run on the VO thread, where reading the odometry is allowed.
  rt.addFrameHook([t, &rt](const FrameResult& r, const FrameFeatures*, const Frame& frame) {
    t->onFrame(r, rt.odometry().lastDetection(), frame, rt.odometry().params());
  });
  rt.addStopHook([t] { t->shutdown(); });
  return tuner;
}

OnlineTunerOptions onlineOptions(const RunConfig& cfg, const Trajectory& ground_truth) {
  OnlineTunerOptions o;
  static_cast<OnlineTunerSettings&>(o) = cfg.online;
  o.knob = parseSecondKnob(cfg.online_knob);
  if (cfg.online_cpu == "auto") {
    const unsigned n = std::thread::hardware_concurrency();
    o.cpu = cfg.online_opencv_threads == 1 && n >= 2 ? static_cast<int>(n) - 1 : -1;
  } else if (cfg.online_cpu == "none") {
    o.cpu = -1;
  } else {
    size_t used = 0;
    int c = -1;
    try {
      c = std::stoi(cfg.online_cpu, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != cfg.online_cpu.size() || c < 0)
      throw std::invalid_argument("online_tuner.cpu = " + cfg.online_cpu + ": must be auto, none or a CPU number >= 0");
    o.cpu = c;
  }
  o.fitness.kind = parseWindowFitness(cfg.online_fitness);
  o.fitness.target_survivors = cfg.online_target_survivors;
  if (o.fitness.kind == WindowFitness::kRpe) o.fitness.ground_truth = ground_truth;
  return o;
}

void printOnlineSummary(std::ostream& os, const OnlineTuner& tuner) {
  const OnlineTuner::Counters c = tuner.counters();
  const std::vector<JobRecord> jobs = tuner.jobs();
  std::vector<double> t;
  for (const auto& j : jobs)
    if (j.trigger_to_applied_ms >= 0) t.push_back(j.trigger_to_applied_ms);
  std::sort(t.begin(), t.end());
  const auto flags = os.flags();
  const auto prec = os.precision();
  os << std::fixed << std::setprecision(1);
  os << "online:     " << c.triggers << " frames below " << tuner.options().trigger_survivors << " survivors, " << c.launched
     << " jobs (" << c.applied << " applied, " << c.aborted << " aborted); triggers ignored: " << c.skipped_busy
     << " job running, " << c.skipped_cooldown << " cooldown, " << c.skipped_window << " window short\n";
  if (!t.empty())
    os << "online:     trigger to applied median " << t[t.size() / 2] << " ms, max " << t.back() << " ms (budget "
       << tuner.options().budget_ms << " ms)\n";
  const ParamSpec* tau = findParam("tau_a");
  for (const auto& j : jobs) {
    os << "  job " << j.job_id << ": trigger frame " << j.trigger_seq << ", window " << j.window_first_seq << ".."
       << j.window_last_seq << ", " << j.evaluations << " evaluations in " << j.duration_ms << " ms, fitness "
       << std::setprecision(3) << j.fitness_before << " -> " << j.fitness_after << std::setprecision(1)
       << ", window survivors " << j.survivors_before << " -> " << j.survivors_after << std::defaultfloat
       << std::setprecision(3) << ", tau_a " << getParam(j.theta_old, *tau) << " -> " << getParam(j.theta_new, *tau)
       << std::fixed << std::setprecision(1);
    if (tuner.options().knob != SecondKnob::kNone) {
      const ParamSpec* k = findParam(knobParam(tuner.options().knob));
      os << ", " << k->name << " " << getParam(j.theta_old, *k) << " -> " << getParam(j.theta_new, *k);
    }
    if (j.aborted) os << "; ABORTED: " << j.message;
    else if (j.applied && j.trigger_to_applied_ms >= 0) os << "; in force " << j.trigger_to_applied_ms << " ms after the trigger";
    else if (j.applied) os << "; applied, not in force before the end";
    else os << "; " << j.message;
    os << "\n";
  }
  os.flags(flags);
  os.precision(prec);
}

ParamsVersionSink::ParamsVersionSink(const std::string& path, std::function<std::optional<VoParams>(int)> lookup,
                                     const std::string& write_to)
    : out_(path, "parameter log", write_to), lookup_(std::move(lookup)) {
  std::string header = "params_version,first_seq,first_utime";
  for (const auto& s : paramTable()) header += std::string(",") + s.name;
  out_.writeLine(header);
}

void ParamsVersionSink::onFrame(const FrameResult& r, const RunCounters&) {
  if (r.status == VoStatus::kBadFrame || !written_.insert(r.params_version).second) return;
  std::ostringstream os;
  os.precision(10);
  os << r.params_version << ',' << r.seq << ',' << r.utime;
  const std::optional<VoParams> p = lookup_ ? lookup_(r.params_version) : std::nullopt;
  for (const auto& s : paramTable()) {
    os << ',';
    if (p) os << getParam(*p, s);
  }
  out_.writeLine(os.str());
}

void ParamsVersionSink::flush() { out_.flush(); }

}  // namespace rgbdvo
