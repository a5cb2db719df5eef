#include "engine/thread_pool.hpp"

#include <algorithm>
#include <string>
#include <system_error>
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

// Share words: [generation : 32 | front : 16 | back : 16].
constexpr int kMaxParts = 0xFFFF;
uint64_t share_word(uint64_t generation, int front, int back) {
  return (generation << 32) | (static_cast<uint64_t>(front) << 16) | static_cast<uint64_t>(back);
}
uint32_t generation_of(uint64_t w) { return static_cast<uint32_t>(w >> 32); }
int front_of(uint64_t w) { return static_cast<int>((w >> 16) & 0xFFFF); }
int back_of(uint64_t w) { return static_cast<int>(w & 0xFFFF); }

}  // namespace

WorkerPool::WorkerPool(int threads) : shares_(std::make_unique<Share[]>(static_cast<size_t>(std::max(1, threads)))) {
  workers_.reserve(static_cast<size_t>(std::max(0, threads - 1)));
  for (int k = 1; k < threads; ++k) {
    try {
      workers_.emplace_back([this, k] { loop(k); });
    } catch (const std::system_error& e) {
      // The workers already started wait on start_: stop and join them before the members
      // they use are destroyed (the destructor does not run for a half-built object).
      stop_workers();
      throw Error("cannot start worker thread " + std::to_string(k) + " of " + std::to_string(threads - 1) + ": " +
                  e.what());
    } catch (...) {  // std::bad_alloc for the thread's state: the same clean-up, then on its way
      stop_workers();
      throw;
    }
  }
}

WorkerPool::~WorkerPool() { stop_workers(); }

void WorkerPool::stop_workers() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_.store(true);
    generation_.fetch_add(1);
  }
  start_.notify_all();
  for (std::thread& t : workers_) t.join();
  workers_.clear();
}

void WorkerPool::claim_parts(int slot, uint64_t generation) {
  const uint32_t tag = static_cast<uint32_t>(generation);
  const int threads = size();
  // Parts done are published once, when this thread finds nothing left to claim: a shared
  // counter bumped per part would move its cache line between the cores every part.
  int done = 0;
  for (int i = 0; i < threads; ++i) {
    Share& share = shares_[static_cast<size_t>((slot + i) % threads)];
    const bool own = i == 0;
    uint64_t w = share.word.load(std::memory_order_acquire);
    while (generation_of(w) == tag && front_of(w) < back_of(w)) {
      const int front = front_of(w), back = back_of(w);
      const uint64_t rest = own ? share_word(generation, front + 1, back) : share_word(generation, front, back - 1);
      if (!share.word.compare_exchange_weak(w, rest, std::memory_order_acq_rel)) continue;  // w reloaded
      fn_(ctx_, own ? front : back - 1, slot);
      ++done;
      w = share.word.load(std::memory_order_acquire);
    }
    if (generation_of(w) != tag) break;  // this run is over and another has begun
  }
  if (done > 0) finished_.fetch_add(done);  // seq_cst: pairs with caller_sleeping_ (no lost wake-up)
}

void WorkerPool::run(int n, PartFn fn, void* ctx) {
  if (n <= 1 || workers_.empty() || n > kMaxParts) {
    for (int k = 0; k < n; ++k) fn(ctx, k, 0);
    return;
  }
  // The previous run has finished every part, so nobody reads these fields any more.
  fn_ = fn;
  ctx_ = ctx;
  finished_.store(0);
  const uint64_t generation = generation_.load() + 1;
  const int threads = size();
  for (int t = 0; t < threads; ++t)
    shares_[static_cast<size_t>(t)].word.store(share_word(generation, static_cast<int>(int64_t{t} * n / threads),
                                                          static_cast<int>(int64_t{t + 1} * n / threads)),
                                               std::memory_order_release);
  generation_.store(generation);  // seq_cst publish: the shares above are visible to whoever sees it
  if (sleeping_workers_.load() > 0) {
    std::lock_guard<std::mutex> lock(mu_);
    start_.notify_all();
  }
  claim_parts(0, generation);
  // Only parts a worker claimed and is still running remain.
  for (int i = 0; i < kSpins && finished_.load(std::memory_order_acquire) < n; ++i) relax();
  if (finished_.load(std::memory_order_acquire) < n) {
    std::unique_lock<std::mutex> lock(mu_);
    caller_sleeping_.store(true);
    done_.wait(lock, [&] { return finished_.load() >= n; });
    caller_sleeping_.store(false);
  }
}

void WorkerPool::loop(int slot) {
  uint64_t seen = 0;  // the generation last worked on; 0 is the one before any run()
  while (true) {
    for (int i = 0; i < kSpins && generation_.load(std::memory_order_acquire) == seen; ++i) relax();
    if (generation_.load(std::memory_order_acquire) == seen) {
      std::unique_lock<std::mutex> lock(mu_);
      sleeping_workers_.fetch_add(1);
      start_.wait(lock, [&] { return generation_.load() != seen; });
      sleeping_workers_.fetch_sub(1);
    }
    // The generation first, then stop_: the destructor sets stop_ before it bumps the
    // generation, so a worker that has seen the final generation also sees stop_. (The
    // other order could take the destructor's generation as a run, then sleep for good.)
    seen = generation_.load();
    if (stop_.load()) return;
    const int before = finished_.load();
    claim_parts(slot, seen);
    // The caller may be asleep waiting for a part this worker finished.
    if (finished_.load() != before && caller_sleeping_.load()) {
      std::lock_guard<std::mutex> lock(mu_);
      done_.notify_one();
    }
  }
}

namespace {

// A GEMM split into parts of one tile width of panels (kernels::panels_per_tile) by a chunk
// of rows, numbered panel-major, so each thread's share is a run of whole panel groups: its
// slice of the weights.
struct GemmSplit {
  int width = 2, groups = 1, chunks = 1;
  int chunk_rows = 0;  // whole tiles; the last chunk takes the rest of the rows
  int parts() const { return groups * chunks; }
};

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
  GemmSplit split;
};

void run_gemm_part(void* ctx, int k, int /*thread*/) {
  const GemmJob& j = *static_cast<const GemmJob*>(ctx);
  const int group = k / j.split.chunks, chunk = k % j.split.chunks;
  const int begin = group * j.split.width, end = std::min(j.b->panels(), begin + j.split.width);
  const int r0 = chunk * j.split.chunk_rows;
  const int rows = chunk + 1 == j.split.chunks ? j.m - r0 : j.split.chunk_rows;
  if (j.a_rows) {
    kernels::packed_gemm_rows(rows, j.a_rows + static_cast<size_t>(r0) * j.segments, j.segments, *j.b, j.c_rows + r0,
                              j.accumulate, *j.epilogue, begin, end);
  } else {
    kernels::packed_gemm(rows, j.a + static_cast<size_t>(r0) * j.lda, j.lda, *j.b,
                         j.c + static_cast<size_t>(r0) * j.ldc, j.ldc, j.accumulate, *j.epilogue, begin, end);
  }
}

// About this many parts per thread: enough that a faster thread can take over a slower
// one's tail, few enough that claiming them costs little.
constexpr int kPartsPerThread = 6;

// Below ~64k multiply-adds a fork-join costs more than it saves: one part.
GemmSplit gemm_split(const WorkerPool* pool, int m, const kernels::PackedMatrix& b) {
  GemmSplit s;
  const int64_t work = static_cast<int64_t>(m) * b.n * b.k;
  if (!pool || pool->size() < 2 || work < (int64_t{1} << 16)) return s;
  s.width = kernels::panels_per_tile(m);  // rows are split only where m > 8, so all chunks share it
  s.groups = (b.panels() + s.width - 1) / s.width;
  const int tiles = (m + kernels::kTileRows - 1) / kernels::kTileRows;
  const int wanted = std::clamp((kPartsPerThread * pool->size() + s.groups - 1) / s.groups, 1, tiles);
  s.chunk_rows = (tiles + wanted - 1) / wanted * kernels::kTileRows;
  s.chunks = (m + s.chunk_rows - 1) / s.chunk_rows;
  // A last chunk of less than a tile joins the one before (the kernel tiles its remainder
  // well; a part of 1-7 rows alone would be latency-bound).
  if (s.chunks > 1 && m - (s.chunks - 1) * s.chunk_rows < kernels::kTileRows) --s.chunks;
  if (s.chunks == 1) s.chunk_rows = m;
  return s;
}

}  // namespace

void parallel_packed_gemm(WorkerPool* pool, int m, const float* a, int lda, const kernels::PackedMatrix& b, float* c,
                          int ldc, bool accumulate, const kernels::Epilogue& epilogue) {
  const GemmSplit split = gemm_split(pool, m, b);
  if (split.parts() < 2) {
    kernels::packed_gemm(m, a, lda, b, c, ldc, accumulate, epilogue);
    return;
  }
  GemmJob job{m, a, lda, c, ldc, nullptr, 0, nullptr, &b, accumulate, &epilogue, split};
  pool->run(split.parts(), run_gemm_part, &job);
}

void parallel_packed_gemm_rows(WorkerPool* pool, int m, const float* const* a, int segments,
                               const kernels::PackedMatrix& b, float* const* c, bool accumulate,
                               const kernels::Epilogue& epilogue) {
  const GemmSplit split = gemm_split(pool, m, b);
  if (split.parts() < 2) {
    kernels::packed_gemm_rows(m, a, segments, b, c, accumulate, epilogue);
    return;
  }
  GemmJob job{m, nullptr, 0, nullptr, 0, a, segments, c, &b, accumulate, &epilogue, split};
  pool->run(split.parts(), run_gemm_part, &job);
}

}  // namespace convmotion
