#pragma once
// A fixed set of worker threads, started once and reused for every frame: the per-point passes
// of the LiDAR front end (deskew, feature scores, correspondence search) and jobs that run beside
// them (the rail extraction). Starting a std::thread per pass costs ~60-140 us on this project's
// 2-core machine (clone, a new stack, the wake-up of an idle virtual CPU), as much as the work of
// a 0.5 ms pass split in two saves; a pool wakes a sleeping worker instead (benchmarks/RESULTS.md,
// "Speed, the thread-pool revision").
//
// Determinism: parallelFor cuts [0, n) into pieces whose bounds depend only on n and the piece
// count, never on which thread runs them or when. A pass that writes only its own indices, and
// its own piece's accumulators, gives the same bits on a pool of any size and on none.
#include <cstddef>
#include <functional>
#include <future>
#include <memory>

namespace raillomer {

class ThreadPool {
 public:
  // threads: the threads that run work, the caller of parallelFor included (so threads - 1
  // workers are started). 1 = no worker: everything runs on the caller. Throws
  // std::invalid_argument outside [1, kMaxThreads].
  explicit ThreadPool(int threads);
  // Runs the jobs already submitted, then joins the workers.
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  static constexpr int kMaxThreads = 64;
  int threads() const { return threads_; }

  // The body of a parallel pass: f(begin, end, piece) over the indices [begin, end) of piece
  // `piece`. It may run on any of the pool's threads.
  using Body = std::function<void(std::size_t begin, std::size_t end, std::size_t piece)>;

  // Runs f over [0, n) cut into `pieces` contiguous pieces, piece c = [n c / pieces,
  // n (c + 1) / pieces) (pieces is clamped to [1, max(n, 1)]). The caller runs pieces too, and
  // every piece no worker has claimed: a worker busy with a submitted job delays nothing.
  // Returns when every piece has run; if f threw, rethrows the first exception caught (every
  // other piece still ran). Safe to call from several threads at once, from a submitted job and
  // from inside f: a caller waits only for pieces other threads have claimed and are running.
  void parallelFor(std::size_t n, std::size_t pieces, const Body& f);

  // The piece count for n indices: one piece per min_per_piece indices (at least 1), at most
  // 4 per thread (so that a worker that starts late still finds work), 1 on a pool of 1 thread.
  std::size_t piecesFor(std::size_t n, std::size_t min_per_piece) const;

  // Runs job on a worker (on a pool of 1 thread: on the caller, now). The future's get()
  // rethrows what the job threw.
  std::future<void> submit(std::function<void()> job);

 private:
  struct Impl;
  int threads_;
  std::unique_ptr<Impl> impl_;
};

// The same on an optional pool (an API whose pool argument may be null): on a null pool, one
// piece f(0, n, 0) on the caller, and piecesFor gives 1.
std::size_t piecesFor(const ThreadPool* pool, std::size_t n, std::size_t min_per_piece);
void parallelFor(ThreadPool* pool, std::size_t n, std::size_t pieces, const ThreadPool::Body& f);

}  // namespace raillomer
