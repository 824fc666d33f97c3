#pragma once
// An OpenMP loop whose body may throw: no exception may leave an OpenMP region, so the one of the
// lowest iteration is kept and rethrown once every iteration has finished (the same error whatever
// the threads' timing). Iterations are handed out one by one
// (their costs differ: images of different sizes, candidate sets of different lengths).
#include <exception>
#include <mutex>

namespace fmloc {

template <typename Task>
void parallel_for(int count, const Task& task) {
  std::exception_ptr failure;
  int failed_at = count;
  std::mutex mutex;
#pragma omp parallel for schedule(dynamic)
  for (int i = 0; i < count; ++i) {
    try {
      task(i);
    } catch (...) {
      const std::lock_guard lock(mutex);
      if (i < failed_at) {
        failure = std::current_exception();
        failed_at = i;
      }
    }
  }
  if (failure) std::rethrow_exception(failure);
}

}  // namespace fmloc
