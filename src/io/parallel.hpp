#pragma once
// fmloc's one parallel loop, on OpenMP's threads, for a body that may throw: no exception may leave
// an OpenMP region, so the one of the lowest iteration is kept and rethrown once the running
// iterations have finished. Iterations are handed out one by one, in order (their costs differ:
// images of different sizes, candidate sets of different lengths, server answers), and none starts
// after one has failed; every lower iteration has started by then, so the error rethrown is the
// one a serial loop would meet first, whatever the threads' timing.
#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>

#include <omp.h>

namespace fmloc {

// The thread count for oneDNN and our OpenMP loops; 0 means all cores (or OMP_NUM_THREADS when set).
inline void set_compute_threads(int threads) {
  // OpenMP's own default, read before fmloc first changes it: every core, or OMP_NUM_THREADS.
  static const int default_threads = std::max(1, omp_get_max_threads());
  omp_set_num_threads(threads > 0 ? threads : default_threads);
}

// Runs task(0) ... task(count - 1) on up to max_threads threads (0: OpenMP's default, all cores;
// more than the cores for work that waits, such as requests to a server).
template <typename Task>
void parallel_for(int count, const Task& task, int max_threads = 0) {
  std::exception_ptr failure;
  int failed_at = count;
  std::atomic<bool> failed = false;
  std::mutex mutex;
  const int threads = max_threads > 0 ? max_threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic) num_threads(threads) if (count > 1 && threads > 1)
  for (int i = 0; i < count; ++i) {
    if (failed) continue;
    try {
      task(i);
    } catch (...) {
      const std::lock_guard lock(mutex);
      failed = true;
      if (i < failed_at) {
        failure = std::current_exception();
        failed_at = i;
      }
    }
  }
  if (failure) std::rethrow_exception(failure);
}

}  // namespace fmloc
