// ThreadPool: bounded concurrency, bounded queue, shutdown states, exceptions never escape.
#include "tuner/thread_pool.hpp"

#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

using namespace rgbdvo;
using namespace std::chrono_literals;

TEST_CASE("ThreadPool never runs more than N tasks at once", "[pool]") {
  for (int n : {1, 2, 3}) {
    ThreadPool pool(n, 4);
    std::atomic<int> now{0}, peak{0}, done{0};
    for (int i = 0; i < 40; ++i) {
      REQUIRE(pool.submit([&] {
        const int c = ++now;
        int p = peak.load();
        while (c > p && !peak.compare_exchange_weak(p, c)) {
        }
        std::this_thread::sleep_for(2ms);
        --now;
        ++done;
      }));
    }
    pool.waitIdle();
    CHECK(done == 40);
    CHECK(peak.load() <= n);
    CHECK(peak.load() >= 1);
    CHECK(pool.peakRunning() <= n);
    CHECK(pool.completed() == 40u);
  }
}

TEST_CASE("ThreadPool queue is bounded: trySubmit fails when full, submit blocks", "[pool]") {
  ThreadPool pool(1, 2);
  std::atomic<bool> release{false};
  std::atomic<int> ran{0};
  auto blocker = [&] {
    while (!release) std::this_thread::sleep_for(1ms);
    ++ran;
  };
  REQUIRE(pool.submit(blocker));
  // Wait until the worker has taken the first task, so the queue is empty.
  for (int i = 0; i < 2000 && pool.running() == 0; ++i) std::this_thread::sleep_for(1ms);
  REQUIRE(pool.running() == 1);
  CHECK(pool.trySubmit(blocker));
  CHECK(pool.trySubmit(blocker));
  CHECK(pool.queued() == 2);
  CHECK_FALSE(pool.trySubmit(blocker));  // full

  std::atomic<bool> submitted{false};
  std::thread t([&] {
    pool.submit(blocker);  // blocks until a slot frees
    submitted = true;
  });
  std::this_thread::sleep_for(50ms);
  CHECK_FALSE(submitted.load());
  release = true;
  t.join();
  CHECK(submitted.load());
  pool.waitIdle();
  CHECK(ran == 4);
}

TEST_CASE("ThreadPool shutdown: drain runs queued tasks, cancel drops them and calls on_cancel", "[pool]") {
  SECTION("drain") {
    ThreadPool pool(2, 16);
    std::atomic<int> ran{0};
    for (int i = 0; i < 10; ++i) REQUIRE(pool.submit([&] { std::this_thread::sleep_for(1ms); ++ran; }));
    pool.shutdown(ThreadPool::ShutdownMode::kDrain);
    CHECK(ran == 10);
    CHECK(pool.state() == ThreadPool::State::kStopped);
    CHECK_FALSE(pool.submit([] {}));
    pool.shutdown();  // idempotent
  }
  SECTION("cancel") {
    ThreadPool pool(1, 16);
    std::atomic<bool> release{false};
    std::atomic<int> ran{0}, cancelled{0};
    REQUIRE(pool.submit([&] {
      while (!release) std::this_thread::sleep_for(1ms);
      ++ran;
    }));
    for (int i = 0; i < 2000 && pool.running() == 0; ++i) std::this_thread::sleep_for(1ms);
    for (int i = 0; i < 5; ++i) REQUIRE(pool.submit([&] { ++ran; }, [&] { ++cancelled; }));
    std::thread t([&] { pool.shutdown(ThreadPool::ShutdownMode::kCancel); });
    std::this_thread::sleep_for(20ms);
    CHECK_FALSE(pool.submit([] {}));  // draining: no new tasks
    release = true;
    t.join();
    CHECK(ran == 1);  // the running task finished, the queued ones did not run
    CHECK(cancelled == 5);
    CHECK(pool.state() == ThreadPool::State::kStopped);
  }
  SECTION("a submitter blocked on a full queue is released by shutdown") {
    ThreadPool pool(1, 1);
    std::atomic<bool> release{false};
    REQUIRE(pool.submit([&] { while (!release) std::this_thread::sleep_for(1ms); }));
    for (int i = 0; i < 2000 && pool.running() == 0; ++i) std::this_thread::sleep_for(1ms);
    REQUIRE(pool.submit([] {}));
    std::atomic<int> result{-1};
    std::thread t([&] { result = pool.submit([] {}) ? 1 : 0; });
    std::this_thread::sleep_for(20ms);
    CHECK(result == -1);
    std::thread s([&] { pool.shutdown(ThreadPool::ShutdownMode::kCancel); });
    t.join();
    CHECK(result == 0);
    release = true;
    s.join();
  }
}

TEST_CASE("ThreadPool reports a throwing task and keeps running", "[pool]") {
  ThreadPool pool(2, 8);
  std::atomic<int> handled{0};
  std::string seen;
  std::mutex mu;
  pool.setErrorHandler([&](const std::string& m) {
    std::lock_guard<std::mutex> lk(mu);
    seen = m;
    ++handled;
  });
  std::atomic<int> ok{0};
  REQUIRE(pool.submit([] { throw std::runtime_error("candidate 7 exploded"); }));
  REQUIRE(pool.submit([] { throw 42; }));
  for (int i = 0; i < 10; ++i) REQUIRE(pool.submit([&] { ++ok; }));
  pool.waitIdle();
  CHECK(ok == 10);
  CHECK(pool.errorCount() == 2u);
  CHECK(handled == 2);
  CHECK(pool.completed() == 12u);
  CHECK(pool.state() == ThreadPool::State::kRunning);
}

TEST_CASE("ThreadPool rejects bad sizes", "[pool]") {
  CHECK_THROWS_AS(ThreadPool(0, 4), std::invalid_argument);
  CHECK_THROWS_AS(ThreadPool(2, 0), std::invalid_argument);
}
