#include "thread_pool.hpp"

namespace convmotion {

WorkerPool::WorkerPool(int threads) {
  for (int k = 1; k < threads; ++k) workers_.emplace_back([this, k] { loop(k); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  start_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void WorkerPool::run(int n, void (*fn)(void*, int), void* ctx) {
  if (n <= 1 || workers_.empty()) {
    for (int k = 0; k < n; ++k) fn(ctx, k);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    fn_ = fn;
    ctx_ = ctx;
    parts_ = n;
    pending_ = n - 1;
    ++generation_;
  }
  start_.notify_all();
  fn(ctx, 0);
  std::unique_lock<std::mutex> lock(mu_);
  done_.wait(lock, [this] { return pending_ == 0; });
}

void WorkerPool::loop(int k) {
  uint64_t seen = 0;
  while (true) {
    void (*fn)(void*, int) = nullptr;
    void* ctx = nullptr;
    {
      std::unique_lock<std::mutex> lock(mu_);
      start_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      if (k >= parts_) continue;
      fn = fn_;
      ctx = ctx_;
    }
    fn(ctx, k);
    std::lock_guard<std::mutex> lock(mu_);
    if (--pending_ == 0) done_.notify_one();
  }
}

}  // namespace convmotion
