// PSO, ecological EA and random search on test functions: convergence within stated
// tolerances and budgets, determinism, seeding, budgets, stop rules, failure handling.
#include "tuner/ecological_ea.hpp"
#include "tuner/pso.hpp"
#include "tuner/random_search.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <thread>

using namespace rgbdvo;

namespace {

// Sphere on [-5.12, 5.12]^n (minimum 0 at x = 0.5 in normalised coordinates).
double sphere(const Eigen::VectorXd& x) {
  double s = 0;
  for (int i = 0; i < x.size(); ++i) {
    const double z = 10.24 * x[i] - 5.12;
    s += z * z;
  }
  return s;
}
// Rosenbrock on [-2, 2]^n (minimum 0 at (1, ..., 1), i.e. x = 0.75).
double rosenbrock(const Eigen::VectorXd& x) {
  double s = 0;
  for (int i = 0; i + 1 < x.size(); ++i) {
    const double a = 4 * x[i] - 2, b = 4 * x[i + 1] - 2;
    s += 100 * (b - a * a) * (b - a * a) + (1 - a) * (1 - a);
  }
  return s;
}

PsoOptions psoPaper(uint64_t seed, int iterations = 20) {
  PsoOptions o;  // 40 particles, c1 = c2 = 2, w = 1, v_max 0.1
  o.common.seed = seed;
  o.common.max_iterations = iterations;
  o.common.stall_iterations = 0;  // run the whole budget
  return o;
}
EaOptions eaPaper(uint64_t seed, int generations) {
  EaOptions o;  // 10 initial, 40 max
  o.common.seed = seed;
  o.common.max_iterations = generations;
  o.common.stall_iterations = 0;
  return o;
}

}  // namespace

TEST_CASE("PSO with the paper's settings (40 x 20) finds the minimum of 2-D sphere and Rosenbrock", "[pso]") {
  ThreadPool pool(2, 8);
  PoolObjective sph(sphere, &pool), ros(rosenbrock, &pool);
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    CAPTURE(seed);
    OptimResult r = optimizePso(2, sph, psoPaper(seed));
    CHECK(r.evaluations == 40 * 21);
    CHECK(r.best_fitness < 1e-2);
    CHECK((r.best_x.array() - 0.5).abs().maxCoeff() < 0.01);
    OptimResult q = optimizePso(2, ros, psoPaper(seed));
    CHECK(q.best_fitness < 0.05);
    CHECK(std::abs(4 * q.best_x[0] - 2 - 1) < 0.25);
    CHECK(std::abs(4 * q.best_x[1] - 2 - 1) < 0.5);
  }
}

TEST_CASE("PSO finds the minimum of 5-D sphere within 100 iterations", "[pso]") {
  ThreadPool pool(2, 8);
  PoolObjective sph(sphere, &pool);
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    CAPTURE(seed);
    CHECK(optimizePso(5, sph, psoPaper(seed, 100)).best_fitness < 0.1);
  }
}

TEST_CASE("Ecological EA finds the minimum of sphere (2-D, 5-D) and 2-D Rosenbrock in 200 generations", "[ea]") {
  ThreadPool pool(2, 8);
  PoolObjective sph(sphere, &pool), ros(rosenbrock, &pool);
  for (uint64_t seed = 1; seed <= 10; ++seed) {
    CAPTURE(seed);
    OptimResult r = optimizeEa(2, sph, eaPaper(seed, 200));
    CHECK(r.best_fitness < 1e-4);
    CHECK(r.evaluations < 4000);  // about 12 children per generation
    CHECK(optimizeEa(5, sph, eaPaper(seed, 200)).best_fitness < 0.01);
    CHECK(optimizeEa(2, ros, eaPaper(seed, 200)).best_fitness < 0.1);
  }
}

TEST_CASE("PSO and EA beat random search under an equal evaluation budget on 5-D sphere", "[pso][ea]") {
  PoolObjective sph(sphere, nullptr);
  std::vector<double> pso, ea, rnd;
  for (uint64_t seed = 1; seed <= 9; ++seed) {
    PsoOptions po = psoPaper(seed, 100);
    po.common.budget.max_evaluations = 2000;
    pso.push_back(optimizePso(5, sph, po).best_fitness);
    EaOptions eo = eaPaper(seed, 1000);
    eo.common.budget.max_evaluations = 2000;
    OptimResult e = optimizeEa(5, sph, eo);
    CHECK(e.evaluations == 2000);
    ea.push_back(e.best_fitness);
    RandomSearchOptions ro;
    ro.common = po.common;
    OptimResult q = optimizeRandom(5, sph, ro);
    CHECK(q.evaluations == 2000);
    rnd.push_back(q.best_fitness);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  CHECK(median(pso) < 0.2 * median(rnd));
  CHECK(median(ea) < 0.2 * median(rnd));
}

TEST_CASE("EA population never exceeds its maximum (and does reach it)", "[ea]") {
  PoolObjective sph(sphere, nullptr);
  for (int max_pop : {12, 40}) {
    EaOptions o = eaPaper(3, 60);
    o.max_population = max_pop;
    int largest = 0;
    o.common.on_iteration = [&](const IterationInfo& info) {
      largest = std::max(largest, info.population_size);
      CHECK(info.population_size <= max_pop);
      CHECK(static_cast<int>(info.population->size()) == info.population_size);
      return true;
    };
    OptimResult r = optimizeEa(3, sph, o);
    CHECK(r.max_population <= max_pop);
    CHECK(r.max_population >= max_pop - (max_pop > 20 ? 4 : 0));  // the bound was approached (12: reached)
    CHECK(largest <= max_pop);
  }
}

TEST_CASE("Same seed gives the same result whatever the thread count, and another seed differs", "[pso][ea][determinism]") {
  // A cheap objective with uneven run times, so that completion order varies between threads.
  auto uneven = [](const Eigen::VectorXd& x) {
    if (x[0] < 0.3) std::this_thread::sleep_for(std::chrono::microseconds(200));
    return rosenbrock(x);
  };
  ThreadPool one(1, 4), three(3, 4);
  PoolObjective a(uneven, &one), b(uneven, &three);
  auto same = [](const OptimResult& p, const OptimResult& q) {
    if (p.history.size() != q.history.size() || p.best_fitness != q.best_fitness) return false;
    for (size_t i = 0; i < p.history.size(); ++i)
      if (p.history[i].x != q.history[i].x || p.history[i].fitness != q.history[i].fitness) return false;
    return true;
  };
  PsoOptions po = psoPaper(11, 8);
  po.particles = 16;
  CHECK(same(optimizePso(3, a, po), optimizePso(3, b, po)));
  EaOptions eo = eaPaper(11, 15);
  CHECK(same(optimizeEa(3, a, eo), optimizeEa(3, b, eo)));
  RandomSearchOptions ro;
  ro.common = po.common;
  ro.batch = 16;
  CHECK(same(optimizeRandom(3, a, ro), optimizeRandom(3, b, ro)));
  PsoOptions po2 = po;
  po2.common.seed = 12;
  CHECK_FALSE(same(optimizePso(3, a, po), optimizePso(3, a, po2)));
}

TEST_CASE("Seeding: particle 0 is the given theta, the next ones the given list, the rest random", "[pso][seed]") {
  std::vector<Eigen::VectorXd> seen;
  PoolObjective rec([&](const Eigen::VectorXd& x) { seen.push_back(x); return sphere(x); }, nullptr);
  PsoOptions o = psoPaper(5, 0);
  o.particles = 6;
  Eigen::VectorXd s0(2), s1(2), s2(2);
  s0 << 0.1, 0.2;
  s1 << 0.3, 0.4;
  s2 << 0.5, 0.5;
  o.common.seeds = {{s0, std::nullopt}, {s1, std::nullopt}, {s2, 0.125}};  // s2: fitness known, reused
  OptimResult r = optimizePso(2, rec, o);
  REQUIRE(r.history.size() == 6u);
  CHECK(r.history[0].x == s0);
  CHECK(r.history[1].x == s1);
  CHECK(r.history[2].x == s2);
  CHECK(r.history[2].reused);
  CHECK(r.history[2].fitness == 0.125);
  CHECK(r.evaluations == 5);  // the reused seed was not evaluated
  REQUIRE(seen.size() == 5u);
  CHECK(seen[0] == s0);
  CHECK(seen[1] == s1);
  CHECK(r.best_fitness == 0.125);  // the reused value counts as found (0.5, 0.5 has f = 0, but it was not evaluated)
  SECTION("too many seeds is an error") {
    o.particles = 2;
    CHECK_THROWS_AS(optimizePso(2, rec, o), std::invalid_argument);
  }
}

TEST_CASE("Budgets and stop rules", "[pso][ea][budget]") {
  PoolObjective sph(sphere, nullptr);
  SECTION("evaluation budget is exact") {
    PsoOptions o = psoPaper(1);
    o.common.budget.max_evaluations = 101;
    OptimResult r = optimizePso(3, sph, o);
    CHECK(r.evaluations == 101);
    CHECK(r.stop == StopReason::kEvaluations);
  }
  SECTION("time budget stops the run and skips candidates not started") {
    ThreadPool pool(2, 4);
    PoolObjective slow([](const Eigen::VectorXd& x) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      return sphere(x);
    }, &pool);
    PsoOptions o = psoPaper(1);
    o.common.budget.max_seconds = 0.1;
    OptimResult r = optimizePso(2, slow, o);
    CHECK(r.stop == StopReason::kTime);
    CHECK(r.evaluations < 40 * 21);
    CHECK(std::isfinite(r.best_fitness));
  }
  SECTION("target fitness") {
    PsoOptions o = psoPaper(1);
    o.common.target_fitness = 0.5;
    OptimResult r = optimizePso(2, sph, o);
    CHECK(r.stop == StopReason::kTarget);
    CHECK(r.best_fitness <= 0.5);
    CHECK(r.iterations < 20);
  }
  SECTION("stall: a flat objective stops after K iterations without improvement") {
    PoolObjective flat([](const Eigen::VectorXd&) { return 1.0; }, nullptr);
    EaOptions o = eaPaper(1, 20);
    o.common.stall_iterations = 3;
    OptimResult r = optimizeEa(2, flat, o);
    CHECK(r.stop == StopReason::kStall);
    CHECK(r.iterations == 3);
  }
  SECTION("callback can stop the run and sees every iteration") {
    PsoOptions o = psoPaper(1);
    std::vector<int> its;
    o.common.on_iteration = [&](const IterationInfo& i) {
      its.push_back(i.iteration);
      CHECK(i.batch->size() == 40u);
      return i.iteration < 4;
    };
    OptimResult r = optimizePso(2, sph, o);
    CHECK(r.stop == StopReason::kCallback);
    CHECK(its == std::vector<int>{0, 1, 2, 3, 4});
    CHECK(r.best_per_iteration.size() == 5u);
    CHECK(std::is_sorted(r.best_per_iteration.rbegin(), r.best_per_iteration.rend()));
  }
}

TEST_CASE("A candidate whose objective throws scores +inf with the message, the run goes on", "[pso][ea]") {
  ThreadPool pool(2, 4);
  PoolObjective bad([](const Eigen::VectorXd& x) {
    if (x[0] < 0.5) throw std::runtime_error("VO failed: too few poses");
    return sphere(x);
  }, &pool);
  OptimResult r = optimizePso(2, bad, psoPaper(2, 5));
  int failed = 0;
  for (const auto& e : r.history)
    if (e.evaluated && !std::isfinite(e.fitness)) {
      ++failed;
      CHECK(e.error == "VO failed: too few poses");
    }
  CHECK(failed > 0);
  CHECK(std::isfinite(r.best_fitness));
  CHECK(r.best_x[0] >= 0.5);
  OptimResult q = optimizeEa(2, bad, eaPaper(2, 10));
  CHECK(std::isfinite(q.best_fitness));
}

TEST_CASE("EA crossover at a real point: single-point for whole genes, blend inside a gene", "[ea]") {
  Eigen::VectorXd a(4), b(4);
  a << 0, 0, 0, 0;
  b << 1, 1, 1, 1;
  CHECK(crossoverAt(a, b, 2.0) == (Eigen::VectorXd(4) << 0, 0, 1, 1).finished());
  CHECK(crossoverAt(a, b, 0.0) == b);
  CHECK(crossoverAt(a, b, 4.0) == a);
  CHECK(crossoverAt(a, b, 9.0) == a);
  Eigen::VectorXd c = crossoverAt(a, b, 1.25);
  CHECK(c[0] == 0);
  CHECK(c[1] == Approx(0.75));
  CHECK(c[2] == 1);
  Eigen::VectorXd one_a(1), one_b(1);
  one_a << 0.2;
  one_b << 0.6;
  CHECK(crossoverAt(one_a, one_b, 0.5)[0] == Approx(0.4));
}

TEST_CASE("Paper's velocity clamp in normalised units", "[pso]") {
  SearchSpace all = SearchSpace::strategy("all");
  std::vector<double> v = paperVelocityClamp(all);
  REQUIRE(v.size() == 5u);
  CHECK(v[0] == Approx(0.005 / (0.2 - 0.001)));    // d_e1_m
  CHECK(v[1] == Approx(0.005 / (0.99 - 0.05)));    // gamma_o1
  CHECK(v[4] > 0.5);                               // tau_a: 0.005 spans most of three decades
}
