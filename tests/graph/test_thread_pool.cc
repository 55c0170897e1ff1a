// ThreadPool: every index runs exactly once in pieces whose bounds depend only on n and the piece
// count; the caller finishes a pass alone while the workers are busy with a job; exceptions of
// passes and jobs reach the caller; a pool of 1 thread and a null pool run everything inline.
#include <atomic>
#include <chrono>
#include <cstddef>
#include <future>
#include <stdexcept>
#include <thread>
#include <vector>

#include "raillomer/graph/thread_pool.h"
#include "raillomer_catch.h"  // last: see tests/support/raillomer_catch.h

namespace {

using raillomer::ThreadPool;

struct Piece {
  std::size_t begin = 0, end = 0;
  int runs = 0;
};

// Records the bounds each piece ran with, and how often each index ran.
std::vector<Piece> runPass(ThreadPool* pool, std::size_t n, std::size_t pieces, std::vector<int>* hits) {
  const std::size_t expected = std::min(std::max<std::size_t>(pieces, 1), std::max<std::size_t>(n, 1));
  std::vector<Piece> out(expected);
  hits->assign(n, 0);
  std::atomic<bool> bad_piece{false};  // Catch's assertions are not for worker threads
  raillomer::parallelFor(pool, n, pieces, [&](std::size_t b, std::size_t e, std::size_t c) {
    if (c >= out.size()) {
      bad_piece = true;
      return;
    }
    out[c].begin = b;
    out[c].end = e;
    ++out[c].runs;
    for (std::size_t i = b; i < e; ++i) ++(*hits)[i];
  });
  CHECK_FALSE(bad_piece);
  return out;
}

}  // namespace

TEST_CASE("a pass runs every index once, in pieces fixed by n and the piece count", "[thread_pool]") {
  ThreadPool one(1), two(2), four(4);
  for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(7), std::size_t(1000), std::size_t(25293)}) {
    for (std::size_t pieces : {std::size_t(1), std::size_t(3), std::size_t(8), std::size_t(50)}) {
      std::vector<int> hits_ref;
      const std::vector<Piece> ref = runPass(nullptr, n, pieces, &hits_ref);
      for (ThreadPool* pool : {&one, &two, &four}) {
        std::vector<int> hits;
        const std::vector<Piece> got = runPass(pool, n, pieces, &hits);
        REQUIRE(got.size() == ref.size());
        for (std::size_t c = 0; c < got.size(); ++c) {
          CHECK(got[c].runs == 1);
          CHECK(got[c].begin == ref[c].begin);
          CHECK(got[c].end == ref[c].end);
          CHECK(got[c].begin == n * c / got.size());
        }
        for (int h : hits) CHECK(h == 1);
        CHECK(hits == hits_ref);
      }
    }
  }
}

TEST_CASE("piece counts: one per min_per_piece indices, at most 4 per thread, 1 without workers", "[thread_pool]") {
  ThreadPool one(1), two(2);
  CHECK(one.piecesFor(100000, 1000) == 1);
  CHECK(raillomer::piecesFor(nullptr, 100000, 1000) == 1);
  CHECK(two.piecesFor(100000, 1000) == 8);
  CHECK(two.piecesFor(3500, 1000) == 3);
  CHECK(two.piecesFor(999, 1000) == 1);
  CHECK(two.piecesFor(0, 1000) == 1);
  CHECK(two.piecesFor(10, 0) == 8);
  CHECK(raillomer::piecesFor(&two, 5000, 1000) == 5);
  CHECK_THROWS_AS(ThreadPool(0), std::invalid_argument);
  CHECK_THROWS_AS(ThreadPool(ThreadPool::kMaxThreads + 1), std::invalid_argument);
}

TEST_CASE("the caller finishes a pass alone while the only worker runs a job", "[thread_pool]") {
  ThreadPool pool(2);
  std::atomic<bool> release{false}, started{false};
  std::future<void> job = pool.submit([&] {
    started = true;
    while (!release) std::this_thread::yield();
  });
  while (!started) std::this_thread::yield();
  // The worker is held by the job: a pass that waited for it would never return.
  const std::thread::id caller = std::this_thread::get_id();
  std::vector<int> ran_on_caller(16, 0);
  pool.parallelFor(16000, 16, [&](std::size_t, std::size_t, std::size_t c) {
    ran_on_caller[c] = std::this_thread::get_id() == caller ? 1 : 0;
  });
  for (int r : ran_on_caller) CHECK(r == 1);
  release = true;
  job.get();
  // Free again, the worker takes part: each piece waits (up to 50 ms, 3.2 s over the 64 pieces:
  // far beyond a wake-up even on a loaded machine) until another thread has run a piece, so the
  // caller cannot take them all before the worker wakes.
  std::atomic<int> on_worker{0};
  pool.parallelFor(64, 64, [&](std::size_t, std::size_t, std::size_t) {
    if (std::this_thread::get_id() != caller) ++on_worker;
    const auto t_end = std::chrono::steady_clock::now() + std::chrono::milliseconds(50);
    while (on_worker == 0 && std::chrono::steady_clock::now() < t_end) std::this_thread::yield();
  });
  CHECK(on_worker > 0);
}

TEST_CASE("exceptions of a pass and of a job reach the caller; the other pieces still run", "[thread_pool]") {
  for (int threads : {1, 2, 3}) {
    ThreadPool pool(threads);
    std::atomic<int> ran{0};
    CHECK_THROWS_WITH(pool.parallelFor(800, 8,
                                       [&](std::size_t, std::size_t, std::size_t c) {
                                         ++ran;
                                         if (c == 3) throw std::runtime_error("piece 3 failed");
                                       }),
                      "piece 3 failed");
    CHECK(ran == 8);
    std::future<void> job = pool.submit([] { throw std::logic_error("job failed"); });
    CHECK_THROWS_WITH(job.get(), "job failed");
    // The pool still works after both.
    std::vector<int> hits;
    runPass(&pool, 100, 4, &hits);
    for (int h : hits) CHECK(h == 1);
  }
  std::atomic<int> ran{0};
  CHECK_THROWS_AS(raillomer::parallelFor(nullptr, 10, 5,
                                         [&](std::size_t, std::size_t, std::size_t) {
                                           ++ran;
                                           throw std::runtime_error("x");
                                         }),
                  std::runtime_error);
  CHECK(ran == 5);
}

TEST_CASE("a pool of 1 thread runs a job on the caller at submit; destruction runs queued jobs", "[thread_pool]") {
  {
    ThreadPool pool(1);
    std::thread::id ran_on;
    std::future<void> job = pool.submit([&] { ran_on = std::this_thread::get_id(); });
    CHECK(ran_on == std::this_thread::get_id());  // already ran
    job.get();
  }
  std::atomic<int> done{0};
  {
    ThreadPool pool(2);
    for (int i = 0; i < 20; ++i) pool.submit([&] {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      ++done;
    });
  }
  CHECK(done == 20);
  // A pass from inside a job, and from inside a piece, returns (no thread waits on a queued task).
  ThreadPool pool(2);
  std::atomic<int> inner{0};
  pool.submit([&] { pool.parallelFor(100, 4, [&](std::size_t b, std::size_t e, std::size_t) { inner += int(e - b); }); })
      .get();
  CHECK(inner == 100);
  inner = 0;
  pool.parallelFor(4, 4, [&](std::size_t, std::size_t, std::size_t) {
    pool.parallelFor(10, 5, [&](std::size_t b, std::size_t e, std::size_t) { inner += int(e - b); });
  });
  CHECK(inner == 40);
}
