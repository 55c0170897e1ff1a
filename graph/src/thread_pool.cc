#include "raillomer/graph/thread_pool.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace raillomer {

namespace {

// Bounds of piece c of [0, n) cut into `pieces`.
std::size_t pieceBegin(std::size_t n, std::size_t pieces, std::size_t c) { return n * c / pieces; }

// One parallelFor call. Shared by the caller and the helper tasks queued for the workers: a
// helper that a worker reaches after every piece was claimed touches only this state, which it
// co-owns, never the caller's f.
struct Pass {
  Pass(std::size_t n_, std::size_t pieces_, const ThreadPool::Body* f_) : n(n_), pieces(pieces_), f(f_) {}
  const std::size_t n, pieces;
  const ThreadPool::Body* f;
  std::atomic<std::size_t> next{0};  // next piece to claim
  std::mutex m;
  std::condition_variable all_done;
  std::size_t done = 0;  // pieces finished (under m)
  std::exception_ptr error;

  // Claims and runs pieces until none is left.
  void drain() {
    for (;;) {
      const std::size_t c = next.fetch_add(1, std::memory_order_relaxed);
      if (c >= pieces) return;
      std::exception_ptr e;
      try {
        (*f)(pieceBegin(n, pieces, c), pieceBegin(n, pieces, c + 1), c);
      } catch (...) {
        e = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(m);
      if (e && !error) error = e;
      if (++done == pieces) all_done.notify_all();
    }
  }
};

// Every piece in order on the calling thread, with the same exception rule as a pool's pass.
void runPieces(std::size_t n, std::size_t pieces, const ThreadPool::Body& f) {
  pieces = std::clamp<std::size_t>(pieces, 1, std::max<std::size_t>(n, 1));
  std::exception_ptr error;
  for (std::size_t c = 0; c < pieces; ++c) {
    try {
      f(pieceBegin(n, pieces, c), pieceBegin(n, pieces, c + 1), c);
    } catch (...) {
      if (!error) error = std::current_exception();
    }
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace

struct ThreadPool::Impl {
  std::mutex m;
  std::condition_variable wake;
  std::deque<std::function<void()>> queue;
  std::atomic<std::size_t> queued{0};  // queue.size(), readable without the lock
  int sleeping = 0;                    // workers waiting on `wake` (under m)
  bool stop = false;
  std::vector<std::thread> workers;

  void push(std::function<void()> task) {
    bool notify;
    {
      std::lock_guard<std::mutex> lock(m);
      queue.push_back(std::move(task));
      queued.store(queue.size(), std::memory_order_release);
      notify = sleeping > 0;
    }
    if (notify) wake.notify_one();
  }

  // A worker that ran a task polls the queue for kSpin before it sleeps: the passes of one frame
  // follow each other within tens of microseconds, and waking a sleeping thread on a virtual
  // machine costs about that much again.
  static constexpr std::chrono::microseconds kSpin{100};

  void work() {
    for (;;) {
      const auto spin_end = std::chrono::steady_clock::now() + kSpin;
      while (queued.load(std::memory_order_acquire) == 0 && std::chrono::steady_clock::now() < spin_end)
        std::this_thread::yield();
      std::function<void()> task;
      {
        std::unique_lock<std::mutex> lock(m);
        ++sleeping;
        wake.wait(lock, [&] { return stop || !queue.empty(); });
        --sleeping;
        if (queue.empty()) return;  // stop, and nothing left to run
        task = std::move(queue.front());
        queue.pop_front();
        queued.store(queue.size(), std::memory_order_release);
      }
      task();  // tasks catch their own exceptions (Pass::drain, std::packaged_task)
    }
  }
};

ThreadPool::ThreadPool(int threads) : threads_(threads), impl_(std::make_unique<Impl>()) {
  if (threads < 1 || threads > kMaxThreads)
    throw std::invalid_argument("ThreadPool: threads must be in [1, " + std::to_string(kMaxThreads) + "], got " +
                                std::to_string(threads));
  impl_->workers.reserve(std::size_t(threads - 1));
  for (int i = 1; i < threads; ++i) impl_->workers.emplace_back([this] { impl_->work(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(impl_->m);
    impl_->stop = true;
  }
  impl_->wake.notify_all();
  for (std::thread& t : impl_->workers) t.join();
}

std::size_t ThreadPool::piecesFor(std::size_t n, std::size_t min_per_piece) const {
  if (threads_ == 1) return 1;
  const std::size_t by_size = n / std::max<std::size_t>(1, min_per_piece);
  return std::clamp<std::size_t>(by_size, 1, 4 * std::size_t(threads_));
}

void ThreadPool::parallelFor(std::size_t n, std::size_t pieces, const Body& f) {
  pieces = std::clamp<std::size_t>(pieces, 1, std::max<std::size_t>(n, 1));
  if (pieces == 1 || impl_->workers.empty()) {
    runPieces(n, pieces, f);
    return;
  }
  auto pass = std::make_shared<Pass>(n, pieces, &f);
  const std::size_t helpers = std::min(impl_->workers.size(), pieces - 1);
  for (std::size_t i = 0; i < helpers; ++i) impl_->push([pass] { pass->drain(); });
  pass->drain();
  std::unique_lock<std::mutex> lock(pass->m);
  pass->all_done.wait(lock, [&] { return pass->done == pass->pieces; });
  if (pass->error) std::rethrow_exception(pass->error);
}

std::future<void> ThreadPool::submit(std::function<void()> job) {
  auto task = std::make_shared<std::packaged_task<void()>>(std::move(job));
  std::future<void> result = task->get_future();
  if (impl_->workers.empty()) {
    (*task)();
  } else {
    impl_->push([task] { (*task)(); });
  }
  return result;
}

std::size_t piecesFor(const ThreadPool* pool, std::size_t n, std::size_t min_per_piece) {
  return pool ? pool->piecesFor(n, min_per_piece) : 1;
}

void parallelFor(ThreadPool* pool, std::size_t n, std::size_t pieces, const ThreadPool::Body& f) {
  if (pool) {
    pool->parallelFor(n, pieces, f);
  } else {
    runPieces(n, pieces, f);
  }
}

}  // namespace raillomer
