#pragma once
// The k best of the values offered, in O(log k) per offer: a heap whose front is the worst one
// kept. `before(a, b)`: a ranks before b, a strict total order, so that the k kept and their order
// are those of sorting every value offered and keeping the first k.
#include <algorithm>
#include <cstddef>
#include <utility>
#include <vector>

namespace fmloc {

template <class T, class Before>
class BestK {
 public:
  BestK(int k, std::size_t offers, Before before)
      : k_(std::min<std::size_t>(static_cast<std::size_t>(std::max(k, 0)), offers)), before_(std::move(before)) {
    heap_.reserve(k_);
  }

  void offer(const T& candidate) {
    if (heap_.size() < k_) {
      heap_.push_back(candidate);
      std::ranges::push_heap(heap_, before_);
    } else if (k_ > 0 && before_(candidate, heap_.front())) {
      std::ranges::pop_heap(heap_, before_);
      heap_.back() = candidate;
      std::ranges::push_heap(heap_, before_);
    }
  }

  std::vector<T> best_first() && {
    std::ranges::sort_heap(heap_, before_);
    return std::move(heap_);
  }

 private:
  std::size_t k_;
  Before before_;
  std::vector<T> heap_;
};

}  // namespace fmloc
