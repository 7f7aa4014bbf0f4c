#include "tuner/thread_pool.hpp"

#include <stdexcept>

namespace rgbdvo {

const char* toString(ThreadPool::State s) {
  switch (s) {
    case ThreadPool::State::kRunning: return "running";
    case ThreadPool::State::kDraining: return "draining";
    case ThreadPool::State::kStopped: return "stopped";
  }
  return "?";
}

ThreadPool::ThreadPool(int threads, int queue_capacity) : capacity_(queue_capacity) {
  if (threads < 1) throw std::invalid_argument("thread pool: threads = " + std::to_string(threads) + ": must be >= 1");
  if (queue_capacity < 1)
    throw std::invalid_argument("thread pool: queue_capacity = " + std::to_string(queue_capacity) + ": must be >= 1");
  workers_.reserve(threads);
  for (int i = 0; i < threads; ++i) workers_.emplace_back([this] { workerLoop(); });
}

ThreadPool::~ThreadPool() { shutdown(ShutdownMode::kDrain); }

bool ThreadPool::submit(Task task, Task on_cancel) { return enqueue({std::move(task), std::move(on_cancel)}, true); }
bool ThreadPool::trySubmit(Task task, Task on_cancel) { return enqueue({std::move(task), std::move(on_cancel)}, false); }

bool ThreadPool::enqueue(Item item, bool block) {
  std::unique_lock<std::mutex> lk(mu_);
  if (block) cv_space_.wait(lk, [&] { return state_ != State::kRunning || static_cast<int>(queue_.size()) < capacity_; });
  if (state_ != State::kRunning || static_cast<int>(queue_.size()) >= capacity_) return false;
  queue_.push_back(std::move(item));
  cv_work_.notify_one();
  return true;
}

void ThreadPool::workerLoop() {
  for (;;) {
    Item item;
    {
      std::unique_lock<std::mutex> lk(mu_);
      cv_work_.wait(lk, [&] { return !queue_.empty() || state_ != State::kRunning; });
      if (queue_.empty()) return;  // draining/stopped and nothing left
      item = std::move(queue_.front());
      queue_.pop_front();
      ++running_;
      if (running_ > peak_running_) peak_running_ = running_;
      cv_space_.notify_one();
    }
    std::string error;
    bool failed = false;
    try {
      if (item.run) item.run();
    } catch (const std::exception& e) {
      failed = true;
      error = e.what();
    } catch (...) {
      failed = true;
      error = "unknown exception (not derived from std::exception)";
    }
    std::function<void(const std::string&)> handler;
    {
      std::lock_guard<std::mutex> lk(mu_);
      --running_;
      ++completed_;
      if (failed) {
        ++errors_;
        last_error_ = error;
        handler = error_handler_;
      }
      if (running_ == 0 && queue_.empty()) cv_idle_.notify_all();
    }
    if (failed && handler) {
      try {
        handler(error);
      } catch (...) {
        // The handler is the last line of reporting; nothing sensible is left to do with its failure.
      }
    }
  }
}

void ThreadPool::waitIdle() {
  std::unique_lock<std::mutex> lk(mu_);
  cv_idle_.wait(lk, [&] { return queue_.empty() && running_ == 0; });
}

void ThreadPool::shutdown(ShutdownMode mode) {
  std::deque<Item> dropped;
  {
    std::unique_lock<std::mutex> lk(mu_);
    if (joining_ || state_ == State::kStopped) {
      // Another call is joining (or has joined): wait for it to finish.
      cv_idle_.wait(lk, [&] { return state_ == State::kStopped; });
      return;
    }
    joining_ = true;
    if (mode == ShutdownMode::kCancel) dropped.swap(queue_);
    state_ = State::kDraining;
    cv_work_.notify_all();
    cv_space_.notify_all();
  }
  for (auto& item : dropped) {
    if (!item.on_cancel) continue;
    try {
      item.on_cancel();
    } catch (...) {
      std::lock_guard<std::mutex> lk(mu_);
      ++errors_;
      last_error_ = "on_cancel threw";
    }
  }
  for (auto& w : workers_)
    if (w.joinable()) w.join();
  std::lock_guard<std::mutex> lk(mu_);
  state_ = State::kStopped;
  cv_idle_.notify_all();
}

ThreadPool::State ThreadPool::state() const {
  std::lock_guard<std::mutex> lk(mu_);
  return state_;
}
int ThreadPool::queued() const {
  std::lock_guard<std::mutex> lk(mu_);
  return static_cast<int>(queue_.size());
}
int ThreadPool::running() const {
  std::lock_guard<std::mutex> lk(mu_);
  return running_;
}
int ThreadPool::peakRunning() const {
  std::lock_guard<std::mutex> lk(mu_);
  return peak_running_;
}
uint64_t ThreadPool::completed() const {
  std::lock_guard<std::mutex> lk(mu_);
  return completed_;
}
uint64_t ThreadPool::errorCount() const {
  std::lock_guard<std::mutex> lk(mu_);
  return errors_;
}
std::string ThreadPool::lastError() const {
  std::lock_guard<std::mutex> lk(mu_);
  return last_error_;
}
void ThreadPool::setErrorHandler(std::function<void(const std::string&)> handler) {
  std::lock_guard<std::mutex> lk(mu_);
  error_handler_ = std::move(handler);
}

TaskGroup::~TaskGroup() {
  std::unique_lock<std::mutex> lk(mu_);
  cv_.wait(lk, [&] { return left_ == 0; });
}

void TaskGroup::finish(const std::string& error) {
  std::lock_guard<std::mutex> lk(mu_);
  if (!error.empty() && error_.empty()) error_ = error;
  if (--left_ == 0) cv_.notify_all();
}

void TaskGroup::run(std::function<void()> fn) {
  {
    std::lock_guard<std::mutex> lk(mu_);
    ++left_;
  }
  auto task = [this, fn = std::move(fn)] {
    try {
      fn();
      finish("");
    } catch (const std::exception& e) {
      finish(e.what());
    } catch (...) {
      finish("unknown exception");
    }
  };
  if (!pool_) {
    task();
    return;
  }
  if (!pool_->submit(task, [this] { finish("cancelled (pool shut down)"); })) finish("thread pool not running");
}

void TaskGroup::wait() {
  std::unique_lock<std::mutex> lk(mu_);
  cv_.wait(lk, [&] { return left_ == 0; });
  if (!error_.empty()) {
    std::string e;
    e.swap(error_);
    throw std::runtime_error(e);
  }
}

}  // namespace rgbdvo
