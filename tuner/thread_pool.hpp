/// A bounded thread pool: a fixed number of workers, a bounded task queue, clean shutdown.
///
/// States (one way only: kRunning -> kDraining -> kStopped, or kRunning -> kStopped):
///  - kRunning:  submit() accepts tasks. When the queue holds `queue_capacity` tasks, submit()
///               blocks until a worker takes one (or the pool is shut down: it then returns
///               false); trySubmit() returns false at once instead of blocking.
///  - kDraining: shutdown(kDrain) was called: no new tasks are accepted (submit returns false),
///               queued tasks still run; shutdown returns once the queue is empty and every
///               worker has been joined.
///  - kStopped:  every worker has been joined. After shutdown(kCancel) the tasks that were still
///               queued did not run; each one's `on_cancel` (if given) was called, in queue order,
///               on the thread that called shutdown. Tasks already running always finish.
/// The destructor calls shutdown(kDrain).
///
/// Exceptions: a task that throws never takes a worker down. The exception is caught, counted
/// (errorCount()), its message kept (lastError()) and passed to the error handler, if one is set.
/// Callers that need a per-task outcome (the tuner: the candidate scores +inf) catch inside
/// the task themselves (see BatchEvaluator in tuner/optimizer.hpp); this is the last line.
///
/// Thread-safe: every member may be called from any thread, except that a task must not call
/// shutdown() or waitIdle() on its own pool (it would wait for itself).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace rgbdvo {

class ThreadPool {
 public:
  using Task = std::function<void()>;
  enum class State { kRunning, kDraining, kStopped };
  enum class ShutdownMode {
    kDrain,   ///< run every queued task, then join
    kCancel,  ///< drop queued tasks (calling their on_cancel), let running ones finish, then join
  };

  /// `threads` >= 1 workers, `queue_capacity` >= 1 queued (not yet running) tasks.
  /// Throws std::invalid_argument otherwise.
  ThreadPool(int threads, int queue_capacity);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  /// Queues `task`; blocks while the queue is full. Returns false (task not queued, on_cancel
  /// not called) when the pool is not kRunning or is shut down while waiting.
  bool submit(Task task, Task on_cancel = nullptr);
  /// As submit() but returns false at once when the queue is full.
  bool trySubmit(Task task, Task on_cancel = nullptr);

  /// Blocks until the queue is empty and no task is running.
  void waitIdle();
  /// Idempotent; a second call waits for the first to finish.
  void shutdown(ShutdownMode mode = ShutdownMode::kDrain);

  State state() const;
  int threads() const { return static_cast<int>(workers_.size()); }
  int queueCapacity() const { return capacity_; }
  /// Tasks queued (not yet started) / running right now.
  int queued() const;
  int running() const;
  /// Most tasks that ran at the same time since construction (never above threads()).
  int peakRunning() const;
  uint64_t completed() const;   ///< tasks that returned or threw
  uint64_t errorCount() const;  ///< tasks that threw
  std::string lastError() const;
  /// Called (on the worker thread, outside the pool lock) with the message of every exception
  /// that escaped a task. The handler itself must not throw (if it does, that is swallowed).
  void setErrorHandler(std::function<void(const std::string&)> handler);

 private:
  struct Item {
    Task run;
    Task on_cancel;
  };
  bool enqueue(Item item, bool block);
  void workerLoop();

  const int capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_work_;   // workers wait for tasks or shutdown
  std::condition_variable cv_space_;  // submitters wait for queue space
  std::condition_variable cv_idle_;   // waitIdle / shutdown wait for quiescence
  std::deque<Item> queue_;
  std::vector<std::thread> workers_;
  State state_ = State::kRunning;
  bool joining_ = false;
  int running_ = 0;
  int peak_running_ = 0;
  uint64_t completed_ = 0;
  uint64_t errors_ = 0;
  std::string last_error_;
  std::function<void(const std::string&)> error_handler_;
};

const char* toString(ThreadPool::State s);

/// Tasks run on a pool (or inline without one) and waited for together: wait() returns when
/// every task ran (or was cancelled) and rethrows the first error as std::runtime_error.
/// run() and wait() are for one thread (the one that owns the group); do not call them from a
/// task of the same pool. The destructor waits too (without rethrowing).
class TaskGroup {
 public:
  explicit TaskGroup(ThreadPool* pool) : pool_(pool && pool->threads() > 1 ? pool : nullptr) {}
  ~TaskGroup();
  TaskGroup(const TaskGroup&) = delete;
  TaskGroup& operator=(const TaskGroup&) = delete;
  /// Queues `fn` (blocks while the pool's queue is full), or runs it now without a pool.
  void run(std::function<void()> fn);
  void wait();

 private:
  void finish(const std::string& error);
  ThreadPool* pool_;
  std::mutex mu_;
  std::condition_variable cv_;
  int left_ = 0;
  std::string error_;
};

}  // namespace rgbdvo
