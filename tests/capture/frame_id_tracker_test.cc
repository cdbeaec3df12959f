#include "capture/frame_id_tracker.h"

#include <gtest/gtest.h>

namespace mvcap {

TEST(FrameIdTracker, CountsGapsBetweenIds) {
  FrameIdTracker t;
  EXPECT_EQ(t.Observe(10), 0);
  EXPECT_EQ(t.Observe(11), 0);
  EXPECT_EQ(t.Observe(14), 2);
  EXPECT_EQ(t.Observe(15), 0);
  EXPECT_EQ(t.skipped(), 2);
  EXPECT_EQ(t.span(), 6);  // ids 10..15
  EXPECT_EQ(t.last_sequence(), 5);
}

TEST(FrameIdTracker, IgnoresDuplicateAndOlderIds) {
  FrameIdTracker t;
  t.Observe(5);
  t.Observe(6);
  EXPECT_EQ(t.Observe(6), -1);
  EXPECT_EQ(t.Observe(3), -1);
  EXPECT_EQ(t.skipped(), 0);
  EXPECT_EQ(t.span(), 2);
}

TEST(FrameIdTracker, UnwrapsSixteenBitGigEVisionIds) {
  // GigE Vision 1.x block ids run 1..65535 and skip 0.
  FrameIdTracker t(65536, 1);
  t.Observe(65534);
  EXPECT_EQ(t.Observe(65535), 0);
  EXPECT_EQ(t.Observe(1), 0);  // wrapped, nothing lost
  EXPECT_EQ(t.Observe(3), 1);  // id 2 lost
  EXPECT_EQ(t.span(), 5);
  EXPECT_EQ(t.skipped(), 1);
}

TEST(FrameIdTracker, CountsGapAcrossWrap) {
  FrameIdTracker t(65536, 1);
  t.Observe(65533);
  EXPECT_EQ(t.Observe(2), 3);  // 65534, 65535, 1 lost
}

}  // namespace mvcap
