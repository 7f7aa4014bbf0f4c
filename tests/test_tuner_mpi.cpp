// `rgbdvo tune` over a dataset end to end: one process vs an MPI job of three (same evaluations,
// same best), a killed rank (the job ends with a message, the journal is kept), and --resume
// after a kill at several points (single process and MPI) reproducing the uninterrupted run.
//
// MPI stays on loopback: the job runs inside `unshare -rn` (a network namespace whose only
// interface is lo, so nothing can leave the machine) with Open MPI restricted to shared memory
// and lo (OMPI_MCA_btl=self,vader, OMPI_MCA_btl_tcp_if_include=lo, OMPI_MCA_oob_tcp_if_include=lo).
#include "test_support.hpp"

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <thread>

using namespace rgbdvo;
namespace fs = std::filesystem;

namespace {

// Exit code of `cmd` (stdout and stderr to `log`), or 128 + signal when it was killed.
int run(const std::string& cmd, const fs::path& log) {
  const int rc = std::system((cmd + " > '" + log.string() + "' 2>&1").c_str());
  if (WIFEXITED(rc)) return WEXITSTATUS(rc);
  if (WIFSIGNALED(rc)) return 128 + WTERMSIG(rc);
  return -1;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// evaluations.csv without the seconds column (the only one that depends on the machine).
std::vector<std::string> evaluations(const fs::path& out) {
  std::ifstream in(out / "evaluations.csv");
  std::vector<std::string> rows;
  int seconds_col = -1;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (seconds_col < 0)
      for (size_t i = 0; i < f.size(); ++i)
        if (f[i] == "seconds") seconds_col = static_cast<int>(i);
    std::string r;
    for (size_t i = 0; i < f.size(); ++i)
      if (static_cast<int>(i) != seconds_col) r += f[i] + ",";
    rows.push_back(r);
  }
  return rows;
}

std::string bestLine(const fs::path& out) {
  std::istringstream s(slurp(out / "summary.txt"));
  for (std::string l; std::getline(s, l);)
    if (l.rfind("best theta", 0) == 0) return l;
  return "";
}

// The dataset: the two shared TUM sequences and a short synthetic one, 16 frames each.
std::string tuneArgs(const fs::path& out) {
  const std::string d = test::dataRoot();
  return " tune --sequence " + d + "/tum_fr1_xyz --sequence " + d + "/tum_fr1_rpy --sequence synth:textured:16 --frames 16"
         " --particles 5 --iterations 3 --stall 0 --threads 1 --report-seeds 2 --no-plot --quiet --out " + out.string() +
         // The paper's method: its cached candidates are the cheapest, and the journal does not
         // depend on the method (the keyframe method's optical flow runs per candidate).
         " --base manual";
}

bool haveData() { return !test::dataPath("tum_fr1_xyz").empty() && !test::dataPath("tum_fr1_rpy").empty(); }

// The uninterrupted single-process run, computed once per test binary.
const fs::path& reference() {
  static const fs::path ref = [] {
    const fs::path out = test::tempDir("tune_ref");
    REQUIRE(run(test::binPath("rgbdvo") + tuneArgs(out), out / "log.txt") == 0);
    return out;
  }();
  return ref;
}

void checkSame(const fs::path& out) {
  const auto a = evaluations(reference()), b = evaluations(out);
  CHECK(a.size() == 1 + 5 * 4);  // header + 4 generations of 5
  REQUIRE(a.size() == b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    CAPTURE(i);
    CHECK(a[i] == b[i]);
  }
  CHECK(slurp(reference() / "best.yaml") == slurp(out / "best.yaml"));
  CHECK(!bestLine(out).empty());
  CHECK(bestLine(reference()) == bestLine(out));
}

#ifdef RGBDVO_MPIEXEC
bool canUnshare() {
  static const bool ok = std::system("unshare -rn sh -c 'ip link set lo up' > /dev/null 2>&1") == 0;
  return ok;
}
// `mpirun -n N rgbdvo-mpi ARGS` (the executable with MPI; `rgbdvo` has none), on loopback only; `env` is put before the command.
std::string mpi(int n, const std::string& args, const std::string& env = "") {
  static const bool once = [] {
    setenv("OMPI_MCA_btl", "self,vader", 1);
    setenv("OMPI_MCA_btl_tcp_if_include", "lo", 1);
    setenv("OMPI_MCA_oob_tcp_if_include", "lo", 1);
    setenv("OMPI_MCA_mpi_yield_when_idle", "1", 1);  // waiting ranks yield the (shared) cores
    return true;
  }();
  (void)once;
  const std::string job = env + " " + RGBDVO_MPIEXEC + " --allow-run-as-root --oversubscribe -n " + std::to_string(n) + " " +
                          test::binPath("rgbdvo-mpi") + args;
  if (!canUnshare()) return job;
  return "unshare -rn sh -c 'ip link set lo up && " + job + "'";
}
#endif

}  // namespace

TEST_CASE("tune: killed at any point, --resume reproduces the uninterrupted run (one process)", "[tune][journal][data]") {
  if (!haveData()) {
    WARN("skipped: tum_fr1_xyz / tum_fr1_rpy not found under " << test::dataRoot());
    return;
  }
  const std::string bin = test::binPath("rgbdvo");
  reference();
  SECTION("killed before the baselines, before iteration 0, before iteration 2") {
    // Score requests: 1 = baselines, 2 = iteration 0, 3 = iteration 1, ...
    for (int k : {1, 2, 4}) {
      CAPTURE(k);
      const fs::path out = test::tempDir("tune_kill_" + std::to_string(k));
      CHECK(run("RGBDVO_TUNE_DIE=0:" + std::to_string(k) + " " + bin + tuneArgs(out), out / "log1.txt") == 128 + SIGKILL);
      CHECK(evaluations(out).size() == (k == 1 ? 0 : 1 + 5 * static_cast<size_t>(k - 2)));  // no journal before the baselines
      REQUIRE(run(bin + " tune --resume " + out.string() + " --threads 2", out / "log2.txt") == 0);
      checkSame(out);
      CHECK_FALSE(fs::exists(out / "evaluations.resume.csv"));
    }
  }
  SECTION("killed again while resuming, then resumed") {
    const fs::path out = test::tempDir("tune_kill_twice");
    CHECK(run("RGBDVO_TUNE_DIE=0:3 " + bin + tuneArgs(out), out / "log1.txt") == 128 + SIGKILL);
    CHECK(run("RGBDVO_TUNE_DIE=0:4 " + bin + " tune --resume " + out.string(), out / "log2.txt") == 128 + SIGKILL);
    CHECK(fs::exists(out / "evaluations.resume.csv"));
    REQUIRE(run(bin + " tune --resume " + out.string(), out / "log3.txt") == 0);
    checkSame(out);
    // The resume replayed iteration 0 without a request, evaluated 1 and 2, died before 3.
    CHECK_THAT(slurp(out / "summary.txt"), Catch::Contains("(15 from the journal)"));
  }
  SECTION("killed from outside (SIGKILL at an arbitrary moment after the first iteration), then resumed") {
    const fs::path out = test::tempDir("tune_kill_ext");
    std::system((bin + tuneArgs(out) + " > '" + (out / "log1.txt").string() + "' 2>&1 & echo $! > '" +
                 (out / "pid").string() + "'")
                    .c_str());
    const auto t0 = std::chrono::steady_clock::now();
    while (evaluations(out).size() < 1 + 5 && std::chrono::steady_clock::now() - t0 < std::chrono::minutes(5))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const int pid = std::stoi(slurp(out / "pid"));
    ::kill(pid, SIGKILL);
    while (fs::exists("/proc/" + std::to_string(pid) + "/status") &&
           slurp("/proc/" + std::to_string(pid) + "/status").find("State:\tZ") == std::string::npos)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    REQUIRE(run(bin + " tune --resume " + out.string(), out / "log2.txt") == 0);
    checkSame(out);
  }
  SECTION("--resume refuses another objective or a folder that is not a tune output") {
    const fs::path out = test::tempDir("tune_resume_bad");
    CHECK(run("RGBDVO_TUNE_DIE=0:3 " + bin + tuneArgs(out), out / "log1.txt") == 128 + SIGKILL);
    CHECK(run(bin + " tune --resume " + out.string() + " --seeds 2", out / "log2.txt") == 2);
    CHECK_THAT(slurp(out / "log2.txt"), Catch::Contains("--seeds cannot be changed"));
    std::ofstream(out / "objective.txt", std::ios::app) << "sequence /other weight 1 frames 0\n";
    CHECK(run(bin + " tune --resume " + out.string(), out / "log3.txt") == 2);
    CHECK_THAT(slurp(out / "log3.txt"), Catch::Contains("objective.txt differs"));
    CHECK(run(bin + " tune --resume " + test::tempDir("tune_resume_none").string(), out / "log4.txt") == 2);
    CHECK_THAT(slurp(out / "log4.txt"), Catch::Contains("args.txt not found"));
  }
}

TEST_CASE("tune: bad dataset usage is a usage error (exit 2) naming the problem", "[tune]") {
  const std::string bin = test::binPath("rgbdvo") + " tune --out " + test::tempDir("tune_usage").string();
  const fs::path log = test::tempDir("tune_usage_log") / "log.txt";
  CHECK(run(bin + " --sequence /x --aggregate median", log) == 2);
  CHECK_THAT(slurp(log), Catch::Contains("aggregate 'median'"));
  CHECK(run(bin + " --dataset /nonexistent/list.txt", log) == 2);
  CHECK_THAT(slurp(log), Catch::Contains("cannot be read"));
  CHECK(run(bin + " --holdout /x", log) == 2);  // nothing to search on
  CHECK(run(bin + " --sequence synth:nosuch:10", log) == 2);
  CHECK_THAT(slurp(log), Catch::Contains("nosuch"));
  CHECK(run(bin + " --sequence synth:textured:0", log) == 2);
  CHECK(run(bin + " --sequence /x --frames -3", log) == 2);
}

#ifdef RGBDVO_MPIEXEC
TEST_CASE("tune under mpirun -n 3 gives the single-process result, a killed rank ends the job, --resume finishes it", "[tune][mpi][data]") {
  if (!haveData()) {
    WARN("skipped: tum_fr1_xyz / tum_fr1_rpy not found under " << test::dataRoot());
    return;
  }
  if (!canUnshare()) WARN("unshare -rn unavailable: the MPI job runs on the host, restricted to lo by OMPI_MCA_* only");
  reference();
  SECTION("same evaluations and best as one process") {
    const fs::path out = test::tempDir("tune_mpi");
    REQUIRE(run(mpi(3, tuneArgs(out)), out / "log.txt") == 0);
    checkSame(out);
    CHECK_THAT(slurp(out / "summary.txt"), Catch::Contains("processes 3 x 1 threads"));
  }
  SECTION("rank 2 killed before iteration 1: clear message, journal kept; resumed by an MPI job and by one process") {
    for (const bool mpi_resume : {true, false}) {
      CAPTURE(mpi_resume);
      const fs::path out = test::tempDir(std::string("tune_mpi_kill") + (mpi_resume ? "_mpi" : "_one"));
      CHECK(run(mpi(3, tuneArgs(out), "RGBDVO_TUNE_DIE=2:3"), out / "log1.txt") != 0);
      const std::string log = slurp(out / "log1.txt");
      CHECK_THAT(log, Catch::Contains("rank 2") && Catch::Contains("signal 9"));
      CHECK_THAT(log, Catch::Contains("--resume " + out.string()));
      CHECK(evaluations(out).size() == 1 + 5);  // iteration 0 is on disk
      const std::string resume = " tune --resume " + out.string();
      REQUIRE(run(mpi_resume ? mpi(3, resume) : test::binPath("rgbdvo") + resume, out / "log2.txt") == 0);
      checkSame(out);
    }
  }
}
#endif
