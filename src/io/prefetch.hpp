#pragma once
// A two-stage pipeline of one producer thread and the caller: Prefetch runs prepare(i, slot) for
// i = 0, 1, ... count - 1 on its own thread, one item ahead of the caller, into two slots that are
// reused from item to item (so that their buffers are allocated once). next() hands the caller
// item after item, in order; an exception of prepare is rethrown there, for its item.
#include <array>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace fmloc {

template <typename Slot>
class Prefetch {
 public:
  using Prepare = std::function<void(int item, Slot& slot)>;

  Prefetch(int count, Prepare prepare) : count_(count), prepare_(std::move(prepare)), thread_([this] { run(); }) {}
  // Stops the thread after the item it is preparing and joins it.
  ~Prefetch() {
    {
      const std::lock_guard lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  Prefetch(const Prefetch&) = delete;
  Prefetch& operator=(const Prefetch&) = delete;

  // The next item, once prepared; the one next() returned before goes back to the thread for
  // reuse. At most count times.
  Slot& next() {
    const auto start = std::chrono::steady_clock::now();
    std::unique_lock lock(mutex_);
    const int item = taken_++;
    changed_.notify_all();
    changed_.wait(lock, [&] { return prepared_ > item; });
    waited_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (failures_[item % 2]) std::rethrow_exception(std::exchange(failures_[item % 2], nullptr));
    return slots_[item % 2];
  }

  // The caller's seconds in next(), waiting for the thread.
  double waited_seconds() const { return waited_s_; }

 private:
  void run() {
    for (int item = 0; item < count_; ++item) {
      {
        // Item i reuses the slot of item i - 2, free once the caller has taken item i - 1.
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [&] { return stop_ || item < 2 || taken_ >= item; });
        if (stop_) return;
      }
      std::exception_ptr failure;
      try {
        prepare_(item, slots_[item % 2]);
      } catch (...) {
        failure = std::current_exception();
      }
      {
        const std::lock_guard lock(mutex_);
        failures_[item % 2] = failure;
        ++prepared_;
      }
      changed_.notify_all();
      if (failure) return;  // the caller stops at this item
    }
  }

  const int count_;
  const Prepare prepare_;
  std::array<Slot, 2> slots_;
  std::array<std::exception_ptr, 2> failures_;
  std::mutex mutex_;
  std::condition_variable changed_;
  int prepared_ = 0, taken_ = 0;
  bool stop_ = false;
  double waited_s_ = 0;
  std::thread thread_;  // last: it starts once everything above is ready
};

}  // namespace fmloc
