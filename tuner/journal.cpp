#include "tuner/journal.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace rgbdvo {

namespace {

std::string num(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

std::string quoted(std::string s) {
  for (char& c : s)
    if (c == '"' || c == '\n' || c == '\r') c = '\'';
  return "\"" + s + "\"";
}

// Splits a line at commas outside double quotes; quotes are removed.
std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out(1);
  bool in_q = false;
  for (char c : line) {
    if (c == '"') in_q = !in_q;
    else if (c == ',' && !in_q) out.emplace_back();
    else out.back() += c;
  }
  return out;
}

bool toDouble(const std::string& s, double* v) {
  if (s.empty()) return false;
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && !std::isnan(*v);
}

bool toInt(const std::string& s, int* v) {
  double d;
  if (!toDouble(s, &d) || d != std::floor(d) || std::abs(d) > 1e9) return false;
  *v = static_cast<int>(d);
  return true;
}

std::vector<double> key(const Eigen::VectorXd& x) { return std::vector<double>(x.data(), x.data() + x.size()); }

}  // namespace

std::string journalHeader(const SearchSpace& space, const std::vector<std::string>& part_names) {
  std::string h = "iteration,particle";
  for (const auto& d : space.dimensions()) h += std::string(",") + d.spec->name;
  for (int d = 0; d < space.dims(); ++d) h += ",x" + std::to_string(d);
  h += ",fitness";
  for (const auto& p : part_names) h += "," + p;
  h += ",seconds,evaluated,error";
  return h;
}

std::string journalRow(const Evaluation& e, const SearchSpace& space, int n_parts) {
  std::string r = std::to_string(e.iteration) + "," + std::to_string(e.index);
  for (int d = 0; d < space.dims(); ++d) r += "," + num(space.toValue(d, e.x[d]), 9);
  for (int d = 0; d < space.dims(); ++d) r += "," + num(e.x[d], 17);
  r += "," + num(e.fitness, 17);
  for (int k = 0; k < n_parts; ++k) r += "," + num(k < static_cast<int>(e.parts.size()) ? e.parts[k] : kInf, 17);
  r += "," + num(e.seconds, 6) + "," + (e.evaluated ? "1" : "0") + "," + quoted(e.error);
  return r;
}

JournalRead readJournal(const std::string& path, const SearchSpace& space, const std::vector<std::string>& part_names) {
  JournalRead out;
  std::ifstream in(path, std::ios::binary);
  if (!in) return out;
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const std::string want = journalHeader(space, part_names);
  size_t pos = 0;
  bool first = true;
  const int n = space.dims(), np = static_cast<int>(part_names.size());
  const size_t fields = 2 + 2 * n + 1 + np + 3;
  while (pos < text.size()) {
    const size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) {  // cut short by a kill
      if (!first) ++out.dropped;
      break;
    }
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    if (first) {
      first = false;
      if (line != want)
        throw std::runtime_error(path + ": header does not match this run (other parameters or sequences):\n  file: " +
                                 line + "\n  run:  " + want);
      continue;
    }
    const std::vector<std::string> f = splitCsv(line);
    Evaluation e;
    e.x.resize(n);
    bool ok = f.size() == fields && toInt(f[0], &e.iteration) && toInt(f[1], &e.index);
    for (int d = 0; ok && d < n; ++d) ok = toDouble(f[2 + n + d], &e.x[d]);
    ok = ok && toDouble(f[2 + 2 * n], &e.fitness);
    e.parts.resize(np);
    for (int k = 0; ok && k < np; ++k) ok = toDouble(f[3 + 2 * n + k], &e.parts[k]);
    int evaluated = 0;
    ok = ok && toDouble(f[fields - 3], &e.seconds) && toInt(f[fields - 2], &evaluated) && (evaluated == 0 || evaluated == 1);
    if (!ok) {
      ++out.dropped;
      continue;
    }
    e.evaluated = evaluated == 1;
    e.error = f[fields - 1];
    if (!e.evaluated) {
      ++out.skipped;
      continue;
    }
    out.rows.push_back(std::move(e));
  }
  return out;
}

ReplayObjective::ReplayObjective(BatchObjective& inner, const std::vector<Evaluation>& known) : inner_(inner) {
  for (const auto& e : known)
    if (e.evaluated) known_.emplace(key(e.x), e);
}

std::vector<Evaluation> ReplayObjective::evaluate(const std::vector<Eigen::VectorXd>& xs, const Deadline& deadline) {
  std::vector<Evaluation> out(xs.size());
  std::vector<Eigen::VectorXd> fresh;
  std::vector<size_t> slot;
  for (size_t i = 0; i < xs.size(); ++i) {
    auto it = known_.find(key(xs[i]));
    if (it == known_.end()) {
      fresh.push_back(xs[i]);
      slot.push_back(i);
      continue;
    }
    Evaluation& e = out[i];
    e.x = xs[i];
    e.fitness = it->second.fitness;
    e.parts = it->second.parts;
    e.seconds = it->second.seconds;
    e.error = it->second.error;
    e.evaluated = true;
    ++replayed_;
  }
  if (!fresh.empty()) {
    std::vector<Evaluation> res = inner_.evaluate(fresh, deadline);
    for (size_t k = 0; k < slot.size(); ++k) out[slot[k]] = std::move(res[k]);
  }
  return out;
}

}  // namespace rgbdvo
