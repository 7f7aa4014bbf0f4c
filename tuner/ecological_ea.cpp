#include "tuner/ecological_ea.hpp"

#include <cmath>
#include <stdexcept>

namespace rgbdvo {

Eigen::VectorXd crossoverAt(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double c) {
  const int n = static_cast<int>(a.size());
  c = std::clamp(c, 0.0, static_cast<double>(n));
  Eigen::VectorXd child(n);
  for (int k = 0; k < n; ++k) {
    if (k + 1 <= c) child[k] = a[k];        // gene wholly left of c
    else if (k >= c) child[k] = b[k];       // wholly right
    else child[k] = a[k] + (k + 1 - c) * (b[k] - a[k]);  // c falls inside gene k
  }
  return child;
}

namespace {

struct Individual {
  Eigen::VectorXd x;
  double fitness = kInf;
  int id = 0;  // birth order: lower = older
};

}  // namespace

OptimResult optimizeEa(int dims, BatchObjective& objective, const EaOptions& opt) {
  if (opt.initial < 1) throw std::invalid_argument("ea: initial = " + std::to_string(opt.initial) + ": must be >= 1");
  if (opt.max_population < opt.initial)
    throw std::invalid_argument("ea: max_population = " + std::to_string(opt.max_population) +
                                ": must be >= initial (" + std::to_string(opt.initial) + ")");
  if (static_cast<int>(opt.common.seeds.size()) > opt.initial)
    throw std::invalid_argument("ea: " + std::to_string(opt.common.seeds.size()) + " seeds for " +
                                std::to_string(opt.initial) + " initial individuals");

  RunTracker tracker(opt.common, dims);
  std::mt19937_64 rng(opt.common.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::normal_distribution<double> step(0.0, opt.mutation_sigma);
  std::normal_distribution<double> cut(0.5 * dims, opt.crossover_sigma * dims);

  std::vector<Evaluation> first = initialBatch(dims, opt.initial, opt.common.seeds, rng, objective, tracker);
  std::vector<Individual> pop;
  int next_id = 0;
  for (const auto& e : first) {
    // Candidates skipped by the budget never lived.
    if (e.evaluated || e.reused) pop.push_back({e.x, e.fitness, next_id});
    ++next_id;
  }
  auto positions = [&] {
    std::vector<Eigen::VectorXd> xs;
    for (const auto& ind : pop) xs.push_back(ind.x);
    return xs;
  };
  tracker.notePopulation(static_cast<int>(pop.size()));
  if (auto stop = tracker.endIteration(0, positions())) return tracker.finish(*stop);

  for (int gen = 1;; ++gen) {
    const double p_interact = static_cast<double>(pop.size()) / opt.max_population;
    std::vector<char> alive(pop.size(), 1);
    int n_alive = static_cast<int>(pop.size());
    std::vector<Eigen::VectorXd> children;
    for (size_t i = 0; i < pop.size(); ++i) {
      if (!alive[i]) continue;
      const bool interact = u01(rng) < p_interact && n_alive >= 2;
      if (!interact) {
        Eigen::VectorXd child = pop[i].x;
        const int gene = std::uniform_int_distribution<int>(0, dims - 1)(rng);
        child[gene] = std::clamp(child[gene] + step(rng), 0.0, 1.0);
        children.push_back(child);
        continue;
      }
      // Partner: uniform among the other living individuals.
      int k = std::uniform_int_distribution<int>(0, n_alive - 2)(rng);
      size_t partner = 0;
      for (size_t j = 0; j < pop.size(); ++j) {
        if (!alive[j] || j == i) continue;
        if (k-- == 0) {
          partner = j;
          break;
        }
      }
      if (u01(rng) < p_interact) {
        // Fight: the fitter survives; on a tie the partner dies.
        const size_t loser = pop[i].fitness <= pop[partner].fitness ? partner : i;
        alive[loser] = 0;
        --n_alive;
      } else {
        children.push_back(crossoverAt(pop[i].x, pop[partner].x, cut(rng)));
      }
    }
    std::vector<Individual> survivors;
    for (size_t i = 0; i < pop.size(); ++i)
      if (alive[i]) survivors.push_back(std::move(pop[i]));
    pop = std::move(survivors);

    children.resize(tracker.allowance(static_cast<int>(children.size())));
    std::vector<Evaluation> batch = objective.evaluate(children, tracker.deadline());
    for (size_t c = 0; c < batch.size(); ++c) {
      batch[c].iteration = gen;
      batch[c].index = next_id;
      Individual child{batch[c].x, batch[c].fitness, next_id++};
      if (!batch[c].evaluated) continue;  // skipped by the deadline: never born
      if (static_cast<int>(pop.size()) >= opt.max_population) {
        // Remove the weakest of population + child; ties: the oldest (lowest id).
        size_t weakest = 0;
        for (size_t j = 1; j < pop.size(); ++j)
          if (pop[j].fitness > pop[weakest].fitness) weakest = j;
        if (child.fitness >= pop[weakest].fitness) continue;  // the child is the weakest
        pop.erase(pop.begin() + static_cast<long>(weakest));
      }
      pop.push_back(std::move(child));
      tracker.notePopulation(static_cast<int>(pop.size()));
    }
    tracker.record(batch);
    if (auto stop = tracker.endIteration(gen, positions())) return tracker.finish(*stop);
  }
}

}  // namespace rgbdvo
