// A small persistent thread pool with a blocking parallel_for. Work items are claimed
// dynamically, but every index writes only its own outputs, so results do not depend on
// scheduling (hoifit's CPU paths are deterministic).
#pragma once
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace hoifit {

class ThreadPool {
 public:
  explicit ThreadPool(unsigned threads = 0);  // 0: std::thread::hardware_concurrency()
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  unsigned size() const { return static_cast<unsigned>(workers_.size()) + 1; }

  // Calls fn(i) for i in [0, n) on the pool's threads and the caller's; returns when all
  // are done. The first exception thrown by fn is rethrown here (the rest are dropped).
  void parallel_for(size_t n, const std::function<void(size_t)>& fn);

 private:
  void worker_loop();
  void run_current();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  const std::function<void(size_t)>* job_ = nullptr;
  size_t job_size_ = 0;
  std::atomic<size_t> next_{0};
  unsigned pending_ = 0;  // workers yet to finish the current generation
  uint64_t generation_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace hoifit
