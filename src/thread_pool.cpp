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

constexpr uint64_t kPartBits = 12, kPartMask = (uint64_t{1} << kPartBits) - 1;
uint64_t generation_of(uint64_t s) { return s >> (2 * kPartBits); }
int next_of(uint64_t s) { return static_cast<int>((s >> kPartBits) & kPartMask); }
int parts_of(uint64_t s) { return static_cast<int>(s & kPartMask); }

}  // namespace

WorkerPool::WorkerPool(int threads) {
  for (int k = 1; k < threads; ++k) workers_.emplace_back([this] { loop(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_.store(true);
    state_.store((generation_of(state_.load()) + 1) << (2 * kPartBits));
  }
  start_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void WorkerPool::claim_parts() {
  uint64_t s = state_.load(std::memory_order_acquire);
  while (next_of(s) < parts_of(s)) {
    if (!state_.compare_exchange_weak(s, s + (uint64_t{1} << kPartBits), std::memory_order_acq_rel)) continue;
    fn_(ctx_, next_of(s));
    finished_.fetch_add(1);  // seq_cst: pairs with caller_sleeping_ (no lost wake-up)
    s = state_.load(std::memory_order_acquire);
  }
}

void WorkerPool::run(int n, void (*fn)(void*, int), void* ctx) {
  if (n <= 1 || workers_.empty() || n > static_cast<int>(kPartMask)) {
    for (int k = 0; k < n; ++k) fn(ctx, k);
    return;
  }
  // The previous run has finished every part, so nobody reads these fields any more.
  fn_ = fn;
  ctx_ = ctx;
  finished_.store(0);
  const uint64_t generation = generation_of(state_.load()) + 1;
  state_.store((generation << (2 * kPartBits)) | static_cast<uint64_t>(n));  // seq_cst publish
  if (sleeping_workers_.load() > 0) {
    std::lock_guard<std::mutex> lock(mu_);
    start_.notify_all();
  }
  claim_parts();
  // Only parts a worker claimed and is still running remain.
  for (int i = 0; i < kSpins && finished_.load(std::memory_order_acquire) < n; ++i) relax();
  if (finished_.load(std::memory_order_acquire) < n) {
    std::unique_lock<std::mutex> lock(mu_);
    caller_sleeping_.store(true);
    done_.wait(lock, [&] { return finished_.load() >= n; });
    caller_sleeping_.store(false);
  }
}

void WorkerPool::loop() {
  uint64_t seen = 0;  // the generation last worked on; 0 is the one before any run()
  while (true) {
    for (int i = 0; i < kSpins && generation_of(state_.load(std::memory_order_acquire)) == seen; ++i) relax();
    if (generation_of(state_.load(std::memory_order_acquire)) == seen) {
      std::unique_lock<std::mutex> lock(mu_);
      sleeping_workers_.fetch_add(1);
      start_.wait(lock, [&] { return generation_of(state_.load()) != seen; });
      sleeping_workers_.fetch_sub(1);
    }
    if (stop_.load()) return;
    seen = generation_of(state_.load(std::memory_order_acquire));
    const int before = finished_.load();
    claim_parts();
    // The caller may be asleep waiting for a part this worker finished.
    if (finished_.load() != before && caller_sleeping_.load()) {
      std::lock_guard<std::mutex> lock(mu_);
      done_.notify_one();
    }
  }
}

namespace {

struct GemmJob {
  int m;
  const float* a;  // contiguous A and C (a_rows == nullptr) ...
  int lda;
  float* c;
  int ldc;
  const float* const* a_rows;  // ... or row tables
  int segments;
  float* const* c_rows;
  const kernels::PackedMatrix* b;
  bool accumulate;
  const kernels::Epilogue* epilogue;
  int parts;
};

void run_gemm_part(void* ctx, int k) {
  const GemmJob& j = *static_cast<const GemmJob*>(ctx);
  const int panels = j.b->panels();
  const int begin = panels * k / j.parts, end = panels * (k + 1) / j.parts;
  if (j.a_rows) {
    kernels::packed_gemm_rows(j.m, j.a_rows, j.segments, *j.b, j.c_rows, j.accumulate, *j.epilogue, begin, end);
  } else {
    kernels::packed_gemm(j.m, j.a, j.lda, *j.b, j.c, j.ldc, j.accumulate, *j.epilogue, begin, end);
  }
}

// Below ~64k multiply-adds a fork-join costs more than it saves.
int gemm_parts(const WorkerPool* pool, int m, const kernels::PackedMatrix& b) {
  const int64_t work = static_cast<int64_t>(m) * b.n * b.k;
  const int parts = pool ? std::min(pool->size(), b.panels()) : 1;
  return (parts < 2 || work < (int64_t{1} << 16)) ? 1 : parts;
}

}  // namespace

void parallel_packed_gemm(WorkerPool* pool, int m, const float* a, int lda, const kernels::PackedMatrix& b, float* c,
                          int ldc, bool accumulate, const kernels::Epilogue& epilogue) {
  const int parts = gemm_parts(pool, m, b);
  if (parts == 1) {
    kernels::packed_gemm(m, a, lda, b, c, ldc, accumulate, epilogue);
    return;
  }
  GemmJob job{m, a, lda, c, ldc, nullptr, 0, nullptr, &b, accumulate, &epilogue, parts};
  pool->run(parts, run_gemm_part, &job);
}

void parallel_packed_gemm_rows(WorkerPool* pool, int m, const float* const* a, int segments,
                               const kernels::PackedMatrix& b, float* const* c, bool accumulate,
                               const kernels::Epilogue& epilogue) {
  const int parts = gemm_parts(pool, m, b);
  if (parts == 1) {
    kernels::packed_gemm_rows(m, a, segments, b, c, accumulate, epilogue);
    return;
  }
  GemmJob job{m, nullptr, 0, nullptr, 0, a, segments, c, &b, accumulate, &epilogue, parts};
  pool->run(parts, run_gemm_part, &job);
}

}  // namespace convmotion
