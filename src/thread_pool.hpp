// A fixed team of worker threads that stay alive across calls, so a forecast pays no thread
// start-up and allocates nothing. Workers spin briefly before sleeping: a forecast at batch 1
// forks and joins a few hundred times, and waking a sleeping thread costs more than a GEMM.
// Parts are claimed, not assigned: whoever is free takes the next one, so when a worker is
// descheduled (a busy machine) the caller does its part instead of waiting for it.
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
  // Runs fn(ctx, k) once for every k in [0, n), on the calling thread and the workers;
  // returns when every part has finished. One run at a time.
  void run(int n, void (*fn)(void*, int), void* ctx);

 private:
  void loop();

  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_, done_;
  // Claims and runs parts of the run published in state_ until none is left. A worker that
  // wakes up late finds its run over (another generation, or no part left) and does nothing:
  // nobody ever waits for a descheduled thread that holds no part.
  void claim_parts();

  // [generation : 40 | next part : 12 | parts : 12], updated with compare-and-swap.
  std::atomic<uint64_t> state_{0};
  std::atomic<int> finished_{0};  // parts done in the current run
  std::atomic<int> sleeping_workers_{0};
  std::atomic<bool> caller_sleeping_{false};
  std::atomic<bool> stop_{false};
  // Written by run() before state_ is published, read by whoever claims a part of it.
  void (*fn_)(void*, int) = nullptr;
  void* ctx_ = nullptr;
};

// packed_gemm with the panels (output columns) split over the pool's threads: each thread
// streams only its share of the weights. Results are bit-identical to one thread's.
void parallel_packed_gemm(WorkerPool* pool, int m, const float* a, int lda, const kernels::PackedMatrix& b, float* c,
                          int ldc, bool accumulate, const kernels::Epilogue& epilogue = {});
// The same for packed_gemm_rows (A and C as row tables).
void parallel_packed_gemm_rows(WorkerPool* pool, int m, const float* const* a, int segments,
                               const kernels::PackedMatrix& b, float* const* c, bool accumulate,
                               const kernels::Epilogue& epilogue = {});

}  // namespace convmotion
