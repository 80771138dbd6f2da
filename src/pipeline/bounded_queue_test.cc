#include "bounded_queue.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

namespace vggt_slam {
namespace {

TEST(BoundedQueue, KeepsOrderAndNeverHoldsMoreThanItsCapacity) {
  BoundedQueue<int> queue(2);
  std::atomic<int> pushed{0};
  std::thread producer([&] {
    for (int i = 0; i < 100; ++i) {
      ASSERT_TRUE(queue.Push(i));
      ++pushed;
    }
    queue.Close();
  });
  std::vector<int> popped;
  while (std::optional<int> item = queue.Pop()) {
    // At most capacity items are ahead of the consumer (+1 being pushed).
    EXPECT_LE(pushed.load() - static_cast<int>(popped.size()), 3);
    popped.push_back(*item);
    if (popped.size() % 10 == 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  producer.join();
  ASSERT_EQ(popped.size(), 100u);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(popped[i], i);
}

TEST(BoundedQueue, CloseReleasesABlockedProducerAndDrains) {
  BoundedQueue<int> queue(1);
  ASSERT_TRUE(queue.Push(1));
  std::atomic<bool> refused{false};
  std::thread producer([&] { refused = !queue.Push(2); });  // blocks: full
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  queue.Close();
  producer.join();
  EXPECT_TRUE(refused);
  EXPECT_EQ(queue.Pop(), 1);  // what was queued before the close
  EXPECT_EQ(queue.Pop(), std::nullopt);
  EXPECT_FALSE(queue.Push(3));
}

}  // namespace
}  // namespace vggt_slam
