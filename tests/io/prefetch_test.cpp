// io/prefetch.hpp: the two-stage pipeline of the map build.
#include "io/prefetch.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

namespace fmloc {
namespace {

struct Slot {
  int item = -1;
  std::vector<int> buffer;
};

TEST(Prefetch, HandsOverEveryItemInOrderInTwoReusedSlots) {
  std::atomic<int> ahead = 0;  // items prepared but not yet taken
  Prefetch<Slot> prefetch(7, [&](int item, Slot& slot) {
    EXPECT_LE(++ahead, 2);
    slot.item = item;
    slot.buffer.assign(1000, item);
  });
  std::vector<const int*> buffers;
  for (int i = 0; i < 7; ++i) {
    Slot& slot = prefetch.next();
    --ahead;
    EXPECT_EQ(slot.item, i);
    EXPECT_EQ(slot.buffer, std::vector<int>(1000, i));
    buffers.push_back(slot.buffer.data());
  }
  for (int i = 2; i < 7; ++i) EXPECT_EQ(buffers[i], buffers[i - 2]) << "item " << i << " got fresh memory";
}

TEST(Prefetch, CountsTheTimeTheConsumerWaits) {
  // Each item takes 20 ms to prepare and none to use: the consumer waits for nearly all of it.
  Prefetch<Slot> slow(6, [](int item, Slot& slot) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    slot.item = item;
  });
  for (int i = 0; i < 6; ++i) EXPECT_EQ(slow.next().item, i);
  EXPECT_GE(slow.waited_seconds(), 0.1);
  // Items ready at once, used slowly: the consumer hardly waits at all, and never longer than it ran.
  Prefetch<Slot> fast(3, [](int item, Slot& slot) { slot.item = item; });
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(fast.next().item, i);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_LT(fast.waited_seconds(), std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
}

TEST(Prefetch, RethrowsAnErrorForItsItemAndPreparesNoMore) {
  std::atomic<int> prepared = 0;
  Prefetch<Slot> prefetch(5, [&](int item, Slot& slot) {
    ++prepared;
    if (item == 2) throw std::runtime_error("item 2 is broken");
    slot.item = item;
  });
  EXPECT_EQ(prefetch.next().item, 0);
  EXPECT_EQ(prefetch.next().item, 1);
  EXPECT_THROW(
      try { prefetch.next(); } catch (const std::runtime_error& e) {
        EXPECT_STREQ(e.what(), "item 2 is broken");
        throw;
      },
      std::runtime_error);
  EXPECT_EQ(prepared, 3);
}

TEST(Prefetch, StopsWhenTheCallerLeavesEarly) {
  std::atomic<int> prepared = 0;
  {
    Prefetch<Slot> prefetch(1000, [&](int, Slot&) { ++prepared; });
    prefetch.next();
  }  // the destructor stops and joins the thread
  EXPECT_LE(prepared, 2);  // the item taken and the one ahead: the next waits for a free slot
}

}  // namespace
}  // namespace fmloc
