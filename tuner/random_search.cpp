#include "tuner/random_search.hpp"

#include <stdexcept>

namespace rgbdvo {

OptimResult optimizeRandom(int dims, BatchObjective& objective, const RandomSearchOptions& opt) {
  if (opt.batch < 1) throw std::invalid_argument("random search: batch = " + std::to_string(opt.batch) + ": must be >= 1");
  if (static_cast<int>(opt.common.seeds.size()) > opt.batch)
    throw std::invalid_argument("random search: more seeds than the batch size");
  RunTracker tracker(opt.common, dims);
  std::mt19937_64 rng(opt.common.seed);
  std::vector<Evaluation> first = initialBatch(dims, opt.batch, opt.common.seeds, rng, objective, tracker);
  std::vector<Eigen::VectorXd> xs;
  for (const auto& e : first) xs.push_back(e.x);
  tracker.notePopulation(opt.batch);
  if (auto stop = tracker.endIteration(0, xs)) return tracker.finish(*stop);
  for (int it = 1;; ++it) {
    xs.clear();
    for (int i = 0; i < opt.batch; ++i) xs.push_back(randomPoint(dims, rng));
    std::vector<Eigen::VectorXd> todo(xs.begin(), xs.begin() + tracker.allowance(opt.batch));
    std::vector<Evaluation> batch = objective.evaluate(todo, tracker.deadline());
    for (size_t i = 0; i < batch.size(); ++i) {
      batch[i].iteration = it;
      batch[i].index = static_cast<int>(i);
    }
    tracker.record(batch);
    if (auto stop = tracker.endIteration(it, xs)) return tracker.finish(*stop);
  }
}

}  // namespace rgbdvo
