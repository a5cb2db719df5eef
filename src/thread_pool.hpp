// A fixed team of worker threads that stay alive across calls, so a forecast pays no thread
// start-up and allocates nothing. Workers spin briefly before sleeping: a forecast at batch 1
// forks and joins a few hundred times, and waking a sleeping thread costs more than a GEMM.
#pragma once

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "kernels/packed_gemm.hpp"

namespace convmotion {

class WorkerPool {
 public:
  explicit WorkerPool(int threads);  // threads - 1 workers; the caller is worker 0
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  // Runs fn(ctx, k) for k in [0, n), n <= size(), k = 0 on the calling thread; returns when
  // every part has finished. One run at a time.
  void run(int n, void (*fn)(void*, int), void* ctx);

 private:
  void loop(int k);

  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_, done_;
  std::atomic<uint64_t> generation_{0};
  std::atomic<int> pending_{0};
  std::atomic<int> sleeping_workers_{0};
  std::atomic<bool> caller_sleeping_{false};
  std::atomic<bool> stop_{false};
  // Written by run() before the generation is bumped, read by workers after they see it.
  int parts_ = 0;
  void (*fn_)(void*, int) = nullptr;
  void* ctx_ = nullptr;
};

// packed_gemm with the panels (output columns) split over the pool's threads: each thread
// streams only its share of the weights. Results are bit-identical to one thread's.
void parallel_packed_gemm(WorkerPool* pool, int m, const float* a, int lda, const kernels::PackedMatrix& b, float* c,
                          int ldc, bool accumulate, const kernels::Epilogue& epilogue = {});

}  // namespace convmotion
