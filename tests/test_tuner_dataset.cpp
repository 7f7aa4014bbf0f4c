// Dataset tuning without processes: dataset files, sharding, aggregates, the score wire format,
// the dataset objective, and the journal + replay that make a killed run resume to the same
// result (every cut point of PSO, EA and random search).
#include "tuner/dataset.hpp"
#include "tuner/journal.hpp"
#include "tuner/shard.hpp"
#include "tuner/tuning.hpp"

#include "test_support.hpp"

#include <cmath>
#include <fstream>

using namespace rgbdvo;

namespace {

double sphere(const Eigen::VectorXd& x) {
  double s = 0;
  for (int i = 0; i < x.size(); ++i) s += (x[i] - 0.3) * (x[i] - 0.3);
  return s;
}

// Evaluates with `fn`, records every batch in a journal text and "dies" (throws) after
// `die_after` candidates have been journaled: the state a kill leaves on disk.
struct Killed : std::runtime_error {
  Killed() : std::runtime_error("killed") {}
};
class JournalingObjective : public BatchObjective {
 public:
  JournalingObjective(BatchObjective& inner, const SearchSpace& space, std::string* text, int die_after)
      : inner_(inner), space_(space), text_(text), die_after_(die_after) {}
  std::vector<Evaluation> evaluate(const std::vector<Eigen::VectorXd>& xs, const Deadline& d) override {
    std::vector<Evaluation> r = inner_.evaluate(xs, d);
    for (auto& e : r) {
      if (die_after_ >= 0 && written_ >= die_after_) {
        *text_ += "3,1,0.5,0.";  // a row cut short by the kill
        throw Killed();
      }
      *text_ += journalRow(e, space_, 1) + "\n";
      ++written_;
    }
    return r;
  }

 private:
  BatchObjective& inner_;
  const SearchSpace& space_;
  std::string* text_;
  int die_after_;
  int written_ = 0;
};

class CountingObjective : public BatchObjective {
 public:
  explicit CountingObjective(PoolObjective::Fn fn) : fn_(std::move(fn)) {}
  std::vector<Evaluation> evaluate(const std::vector<Eigen::VectorXd>& xs, const Deadline&) override {
    std::vector<Evaluation> out;
    for (const auto& x : xs) {
      Evaluation e;
      e.x = x;
      e.fitness = fn_(x);
      e.parts = {e.fitness * 2};
      e.evaluated = true;
      out.push_back(e);
      ++calls;
    }
    return out;
  }
  int calls = 0;

 private:
  PoolObjective::Fn fn_;
};

std::string write(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p) << text;
  return p.string();
}

}  // namespace

TEST_CASE("dataset files: weights, frame limits, holdout, relative folders, errors with file and line", "[dataset]") {
  const auto dir = test::tempDir("dataset_file");
  const std::string f = write(dir / "set.txt",
                              "# two sequences and a holdout\n"
                              "seqA 2.5\n"
                              "/abs/seqB weight=0.5 frames=100  # trailing comment\n"
                              "\n"
                              "synth:textured:40:3 holdout\n");
  const auto e = readDatasetFile(f);
  REQUIRE(e.size() == 3);
  CHECK(e[0].spec == (dir / "seqA").string());
  CHECK(e[0].weight == 2.5);
  CHECK_FALSE(e[0].holdout);
  CHECK(e[1].spec == "/abs/seqB");
  CHECK(e[1].weight == 0.5);
  CHECK(e[1].max_frames == 100);
  CHECK(e[2].spec == "synth:textured:40:3");
  CHECK(e[2].holdout);
  CHECK(estimateFrames(e[2]) == 40);

  CHECK_THROWS_WITH(readDatasetFile(write(dir / "bad1.txt", "a\nb weight=-1\n")), Catch::Contains("bad1.txt:2") && Catch::Contains("weight"));
  CHECK_THROWS_WITH(readDatasetFile(write(dir / "bad2.txt", "a frames=x\n")), Catch::Contains("bad2.txt:1") && Catch::Contains("frames"));
  CHECK_THROWS_WITH(readDatasetFile(write(dir / "bad3.txt", "a foo\n")), Catch::Contains("unexpected 'foo'"));
  CHECK_THROWS_WITH(readDatasetFile(write(dir / "bad4.txt", "synth:textured:zero\n")), Catch::Contains("FRAMES"));
  CHECK_THROWS_WITH(readDatasetFile(write(dir / "empty.txt", "# nothing\n")), Catch::Contains("no entries"));
  CHECK_THROWS_WITH(readDatasetFile((dir / "missing.txt").string()), Catch::Contains("cannot be read"));
}

TEST_CASE("sharding puts the largest sequences first onto the least-loaded process, deterministically", "[dataset]") {
  CHECK(shardByCost({100, 100, 100}, 3) == std::vector<int>{0, 1, 2});
  CHECK(shardByCost({800, 150, 75, 20}, 2) == std::vector<int>{0, 1, 1, 1});
  CHECK(shardByCost({10, 10, 10, 10}, 2) == std::vector<int>{0, 1, 0, 1});
  CHECK(shardByCost({5, 5}, 4) == std::vector<int>{0, 1});
  CHECK(shardByCost({5, 5}, 1) == std::vector<int>{0, 0});
  CHECK_THROWS(shardByCost({1}, 0));
}

TEST_CASE("aggregates: normalised mean, mean, max, normalised max, and a failed sequence fails the candidate", "[dataset]") {
  const std::vector<double> v{0.02, 0.01}, w{1, 3}, b{0.04, 0.005};
  CHECK(aggregate(Aggregate::kMean, v, w, {}) == Approx((0.02 + 3 * 0.01) / 4));
  CHECK(aggregate(Aggregate::kNorm, v, w, b) == Approx((0.5 + 3 * 2.0) / 4));
  CHECK(aggregate(Aggregate::kMax, v, w, {}) == 0.02);
  CHECK(aggregate(Aggregate::kNormMax, v, w, b) == 2.0);
  CHECK(std::isinf(aggregate(Aggregate::kNorm, {0.01, kInf}, w, b)));
  CHECK_THROWS(aggregate(Aggregate::kNorm, v, w, {}));
  CHECK(parseAggregate("norm-max") == Aggregate::kNormMax);
  CHECK_THROWS_AS(parseAggregate("median"), std::invalid_argument);
}

TEST_CASE("score requests and shares survive the wire format exactly", "[dataset]") {
  ScoreRequest r;
  r.sets = {{SetRef::kCandidate, {0.1, 1.0 / 3.0, 0.9}}, {SetRef::kOp2, {}}};
  r.sequences = {2, 0, 1};
  r.seeds = {1, 7};
  r.seconds_left = 12.5;
  const ScoreRequest d = decodeRequest(encodeRequest(r));
  CHECK(d.sets.size() == 2);
  CHECK(d.sets[0].x == r.sets[0].x);
  CHECK(d.sets[1].kind == SetRef::kOp2);
  CHECK(d.sequences == r.sequences);
  CHECK(d.seeds == r.seeds);
  CHECK(d.seconds_left == 12.5);
  CHECK_FALSE(d.stop);
  CHECK_THROWS(decodeRequest(encodeRequest(r).substr(3)));

  // Sequence 0 and 2 on rank 1, sequence 1 on rank 0.
  const std::vector<int> owner{1, 0, 1};
  ScoreTable t(r.tasks());
  for (size_t i = 0; i < t.size(); ++i) {
    t[i].value = 0.001 * static_cast<double>(i) + 1e-17;
    t[i].seconds = static_cast<double>(i);
    t[i].evaluated = true;
    t[i].tracked = static_cast<int>(i);
    t[i].error = i % 3 ? "" : "seq (VO seed 1): " + std::to_string(i);
  }
  ScoreTable merged(r.tasks());
  decodeShare(encodeShare(r, t, owner, 1), r, owner, 1, merged);
  for (size_t set = 0; set < 2; ++set)
    for (size_t q = 0; q < 3; ++q)
      for (size_t s = 0; s < 2; ++s) {
        const size_t i = r.index(set, q, s);
        CAPTURE(set, q, s);
        if (owner[r.sequences[q]] == 1) {
          CHECK(merged[i].value == t[i].value);
          CHECK(merged[i].error == t[i].error);
          CHECK(merged[i].tracked == t[i].tracked);
          CHECK(merged[i].evaluated);
        } else {
          CHECK_FALSE(merged[i].evaluated);
        }
      }
}

TEST_CASE("the dataset objective aggregates per-sequence seed means in sequence order", "[dataset]") {
  // A backend whose run value is a function of (x0, sequence, seed).
  class Fake : public ScoreBackend {
   public:
    ScoreTable score(const ScoreRequest& r) override {
      last = r;
      ScoreTable t(r.tasks());
      for (size_t k = 0; k < r.sets.size(); ++k)
        for (size_t q = 0; q < r.sequences.size(); ++q)
          for (size_t s = 0; s < r.seeds.size(); ++s) {
            RunScore& x = t[r.index(k, q, s)];
            x.evaluated = !(skip_candidate == static_cast<int>(k));
            x.value = r.sets[k].x[0] * (r.sequences[q] + 1) + 0.001 * static_cast<double>(r.seeds[s]);
            if (fail_sequence == r.sequences[q] && k == 1) {
              x.value = kInf;
              x.error = "S" + std::to_string(r.sequences[q]) + " (VO seed " + std::to_string(r.seeds[s]) + "): lost";
            }
            x.seconds = 0.5;
          }
      return t;
    }
    ScoreRequest last;
    int skip_candidate = -1, fail_sequence = -1;
  } fake;
  DatasetObjective obj(fake, {3, 1}, {1, 1}, {0.1, 0.2}, Aggregate::kNorm, {1, 2});
  Eigen::VectorXd a(1), b(1), c(1);
  a << 0.5;
  b << 0.25;
  c << 0.75;
  fake.fail_sequence = 1;
  fake.skip_candidate = 2;
  const auto r = obj.evaluate({a, b, c}, Deadline{});
  CHECK(fake.last.sequences == std::vector<int>{3, 1});
  REQUIRE(r.size() == 3);
  const double s3 = 0.5 * 4 + 0.0015, s1 = 0.5 * 2 + 0.0015;
  CHECK(r[0].evaluated);
  CHECK(r[0].parts == std::vector<double>{s3, s1});
  CHECK(r[0].fitness == (s3 / 0.1 + s1 / 0.2) / 2);
  CHECK(r[0].seconds == 2.0);
  CHECK(r[0].error.empty());
  CHECK(std::isinf(r[1].fitness));
  CHECK(r[1].error == "S1 (VO seed 1): lost");
  CHECK_FALSE(r[2].evaluated);
  CHECK(std::isinf(r[2].fitness));
}

TEST_CASE("journal rows round-trip exactly, a cut-short last row and malformed rows are dropped", "[dataset][journal]") {
  const SearchSpace space = tuningSpace("all");
  const std::vector<std::string> parts{"ate_a"};
  const auto dir = test::tempDir("journal");
  Evaluation e;
  e.x = Eigen::VectorXd(5);
  e.x << 0.1, 1.0 / 3.0, 0.7, 0.123456789012345678, 1.0;
  e.fitness = 0.0123456789012345678;
  e.parts = {std::nextafter(0.02, 1.0)};
  e.evaluated = true;
  e.iteration = 4;
  e.index = 17;
  e.seconds = 1.25;
  Evaluation f = e;
  f.x[0] = 0.2;
  f.fitness = kInf;
  f.parts = {kInf};
  f.error = "tum (VO seed 1): \"quoted\", with a comma";
  Evaluation g = e;
  g.x[0] = 0.3;
  g.evaluated = false;
  g.parts.clear();
  const std::string h = journalHeader(space, parts);
  const std::string text = h + "\n" + journalRow(e, space, 1) + "\n" + journalRow(f, space, 1) + "\n" +
                           journalRow(g, space, 1) + "\n" + "1,2,zz\n" + journalRow(e, space, 1).substr(0, 40);
  const JournalRead jr = readJournal(write(dir / "evaluations.csv", text), space, parts);
  REQUIRE(jr.rows.size() == 2);
  CHECK(jr.skipped == 1);
  CHECK(jr.dropped == 2);
  CHECK(jr.rows[0].x == e.x);
  CHECK(jr.rows[0].fitness == e.fitness);
  CHECK(jr.rows[0].parts == e.parts);
  CHECK(jr.rows[0].iteration == 4);
  CHECK(jr.rows[0].index == 17);
  CHECK(std::isinf(jr.rows[1].fitness));
  CHECK(jr.rows[1].error == "tum (VO seed 1): 'quoted', with a comma");
  CHECK(readJournal((dir / "none.csv").string(), space, parts).rows.empty());
  CHECK_THROWS_WITH(readJournal(write(dir / "other.csv", h + ",extra\n"), space, parts), Catch::Contains("header does not match"));
}

TEST_CASE("a search killed after any number of evaluations resumes from its journal to the same result", "[dataset][journal]") {
  const SearchSpace space = tuningSpace("all");
  for (const std::string method : {"pso", "ea", "random"}) {
    CAPTURE(method);
    CommonOptions common;
    common.seed = 3;
    common.max_iterations = 4;
    common.stall_iterations = 0;
    const int particles = method == "ea" ? 40 : 6;  // EA: 10 initial individuals
    CountingObjective plain(sphere);
    const OptimResult ref = runMethod(method, 5, plain, common, particles);
    const int total = plain.calls;
    REQUIRE(total > 12);
    for (int cut = 0; cut <= total; cut += 1) {
      CAPTURE(cut);
      std::string text = journalHeader(space, {"p"}) + "\n";
      CountingObjective first(sphere);
      JournalingObjective journaled(first, space, &text, cut);
      try {
        runMethod(method, 5, journaled, common, particles);
      } catch (const Killed&) {
      }
      const auto dir = test::tempDir("resume_cut");
      const JournalRead jr = readJournal(write(dir / "evaluations.csv", text), space, {"p"});
      CHECK(static_cast<int>(jr.rows.size()) == std::min(cut, total));
      CountingObjective second(sphere);
      ReplayObjective replay(second, jr.rows);
      const OptimResult res = runMethod(method, 5, replay, common, particles);
      // (EA can propose an x it already evaluated, e.g. crossing two equal parents: the journal answers that too.)
      CHECK(second.calls <= total - std::min(cut, total));
      if (method != "ea") CHECK(second.calls == total - std::min(cut, total));
      CHECK(res.best_fitness == ref.best_fitness);
      CHECK(res.best_x == ref.best_x);
      CHECK(res.evaluations == ref.evaluations);
      REQUIRE(res.history.size() == ref.history.size());
      for (size_t i = 0; i < res.history.size(); ++i) {
        CHECK(res.history[i].x == ref.history[i].x);
        CHECK(res.history[i].fitness == ref.history[i].fitness);
        CHECK(res.history[i].parts == ref.history[i].parts);
      }
    }
  }
}

TEST_CASE("search boxes: all, tau_a, or any list of parameter-table names with the table's bounds", "[dataset]") {
  CHECK(tuningSpace("all").dims() == 5);
  CHECK(tuningSpace("tau_a").dims() == 1);
  const SearchSpace s = tuningSpace("all,max_hamming", 2e-4, 5e-3);
  REQUIRE(s.dims() == 6);
  CHECK(std::string(s.dimensions()[5].spec->name) == "max_hamming");
  CHECK(s.dimensions()[5].lo == findParam("max_hamming")->lo);
  CHECK(s.dimensions()[4].lo == 2e-4);
  CHECK(tuningSpace("gamma_o1,ransac_draws").dims() == 2);
  CHECK_THROWS_WITH(tuningSpace("all,nosuch"), Catch::Contains("'nosuch' is not a parameter"));
  CHECK_THROWS_WITH(tuningSpace("all,tau_a"), Catch::Contains("given twice"));
  CHECK_THROWS(tuningSpace("seed"));
  // What the cache can serve: RANSAC knobs yes, detection knobs and tau_A below tau_lo no.
  VoParams p = namedParams("op2"), q = p;
  q.max_hamming = 80;
  q.ransac_draws = 300;
  CHECK(cacheServes(p, 1e-4, q));
  q.akaze_octaves = 3;
  std::string why;
  CHECK_FALSE(cacheServes(p, 1e-4, q, &why));
  CHECK_THAT(why, Catch::Contains("akaze_octaves"));
  q = p;
  q.tau_a = 5e-5;
  CHECK_FALSE(cacheServes(p, 1e-4, q));
}
