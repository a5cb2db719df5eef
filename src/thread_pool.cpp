#include "thread_pool.hpp"

#include <algorithm>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace convmotion {
namespace {

constexpr int kSpins = 20000;  // about 0.1-0.5 ms of polling before sleeping

inline void relax() {
#if defined(__x86_64__)
  _mm_pause();
#else
  std::this_thread::yield();
#endif
}

}  // namespace

WorkerPool::WorkerPool(int threads) {
  for (int k = 1; k < threads; ++k) workers_.emplace_back([this, k] { loop(k); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_.store(true);
    generation_.fetch_add(1);
  }
  start_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void WorkerPool::run(int n, void (*fn)(void*, int), void* ctx) {
  if (n <= 1 || workers_.empty()) {
    for (int k = 0; k < n; ++k) fn(ctx, k);
    return;
  }
  parts_ = n;
  fn_ = fn;
  ctx_ = ctx;
  pending_.store(static_cast<int>(workers_.size()));
  generation_.fetch_add(1);  // seq_cst: pairs with the workers' sleeping_workers_ increment
  if (sleeping_workers_.load() > 0) {
    std::lock_guard<std::mutex> lock(mu_);
    start_.notify_all();
  }
  fn(ctx, 0);
  for (int i = 0; i < kSpins && pending_.load(std::memory_order_acquire) > 0; ++i) relax();
  if (pending_.load(std::memory_order_acquire) > 0) {
    std::unique_lock<std::mutex> lock(mu_);
    caller_sleeping_.store(true);
    done_.wait(lock, [this] { return pending_.load() == 0; });
    caller_sleeping_.store(false);
  }
}

void WorkerPool::loop(int k) {
  // Generation 0 is the one before any run(): a worker that starts late must still see the
  // first run's bump rather than take it as its starting point.
  uint64_t seen = 0;
  while (true) {
    for (int i = 0; i < kSpins && generation_.load(std::memory_order_acquire) == seen; ++i) relax();
    if (generation_.load(std::memory_order_acquire) == seen) {
      std::unique_lock<std::mutex> lock(mu_);
      sleeping_workers_.fetch_add(1);
      start_.wait(lock, [&] { return generation_.load() != seen; });
      sleeping_workers_.fetch_sub(1);
    }
    seen = generation_.load(std::memory_order_acquire);
    if (stop_.load()) return;
    if (k < parts_) fn_(ctx_, k);
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1 && caller_sleeping_.load()) {
      std::lock_guard<std::mutex> lock(mu_);
      done_.notify_one();
    }
  }
}

namespace {

struct GemmJob {
  int m;
  const float* a;
  int lda;
  const kernels::PackedMatrix* b;
  float* c;
  int ldc;
  bool accumulate;
  const kernels::Epilogue* epilogue;
  int parts;
};

void run_gemm_part(void* ctx, int k) {
  const GemmJob& j = *static_cast<const GemmJob*>(ctx);
  const int panels = j.b->panels();
  const int begin = panels * k / j.parts, end = panels * (k + 1) / j.parts;
  kernels::packed_gemm(j.m, j.a, j.lda, *j.b, j.c, j.ldc, j.accumulate, *j.epilogue, begin, end);
}

}  // namespace

void parallel_packed_gemm(WorkerPool* pool, int m, const float* a, int lda, const kernels::PackedMatrix& b, float* c,
                          int ldc, bool accumulate, const kernels::Epilogue& epilogue) {
  // Below ~64k multiply-adds a fork-join costs more than it saves.
  const int64_t work = static_cast<int64_t>(m) * b.n * b.k;
  const int parts = pool ? std::min(pool->size(), b.panels()) : 1;
  if (parts < 2 || work < (int64_t{1} << 16)) {
    kernels::packed_gemm(m, a, lda, b, c, ldc, accumulate, epilogue);
    return;
  }
  GemmJob job{m, a, lda, &b, c, ldc, accumulate, &epilogue, parts};
  pool->run(parts, run_gemm_part, &job);
}

}  // namespace convmotion
