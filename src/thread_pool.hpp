// A fixed team of worker threads that stay alive across calls, so a forecast pays no thread
// start-up and allocates nothing.
#pragma once

#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

namespace convmotion {

class WorkerPool {
 public:
  explicit WorkerPool(int threads);  // threads - 1 workers; the caller is worker 0
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }
  // Runs fn(ctx, k) for k in [0, n), n <= size(), k = 0 on the calling thread; returns when
  // every part has finished.
  void run(int n, void (*fn)(void*, int), void* ctx);

 private:
  void loop(int k);

  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_, done_;
  uint64_t generation_ = 0;
  int parts_ = 0, pending_ = 0;
  void (*fn_)(void*, int) = nullptr;
  void* ctx_ = nullptr;
  bool stop_ = false;
};

}  // namespace convmotion
