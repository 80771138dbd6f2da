#include "vggt_slam/pipeline/sam3_segmenter.h"

#include <gtest/gtest.h>

#include "vggt_slam/io/image.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace {

TEST(Sam3SegmenterTest, EachQueryBecomesAnInstanceWithItsOwnMaskBlock) {
  Sam3Detections detections;
  detections.num_instances = 2;
  detections.mask_height = 2;
  detections.mask_width = 3;
  for (int i = 0; i < 12; ++i) {
    detections.mask_logits.push_back(static_cast<float>(i));
  }
  detections.boxes = {{0.5f, 0.5f, 0.2f, 0.2f}, {0.1f, 0.1f, 0.1f, 0.1f}};
  detections.scores = {0.9f, 0.2f};
  detections.presence = 0.75f;
  const Segmentation segmentation = ToSegmentation(detections);
  EXPECT_EQ(segmentation.presence, 0.75f);
  ASSERT_EQ(segmentation.instances.size(), 2u);
  EXPECT_EQ(segmentation.instances[1].score, 0.2f);
  const ImageF& second = segmentation.instances[1].mask_logits;
  ASSERT_EQ(second.rows(), 2);
  ASSERT_EQ(second.cols(), 3);
  // Row-major: instance 1 starts at logit 6; (row 1, column 2) is 6 + 5.
  EXPECT_EQ(second(0, 0), 6.0f);
  EXPECT_EQ(second(1, 2), 11.0f);
  detections.scores.pop_back();
  EXPECT_THROW(ToSegmentation(detections), InternalError);
}

TEST(Sam3SegmenterTest, TinyModelSegmentsAKeyframeAsTheDetectorDoes) {
  Sam3Options options;
  options.model_path = testing::SourceDir() /
                       "tests/fixtures/sam3/sam3_tiny.weights.safetensors";
  options.model_config =
      testing::SourceDir() / "models/configs/sam3-tiny-test.json";
  options.device = ComputeDevice::kCpu;
  Sam3ObjectSegmenter segmenter(options);
  EXPECT_NE(segmenter.Describe().find("sam3-tiny-test"), std::string::npos)
      << segmenter.Describe();
  const ImageU8 image = ReadImage(testing::SharedPath(
      "data/sevenscenes_redkitchen/frame-000000.color.jpg"));
  const Segmentation segmentation = segmenter.Segment(image, "a kettle");
  const Sam3Detections reference =
      Sam3Detector(options).Detect(image, "a kettle");
  ASSERT_EQ(static_cast<int>(segmentation.instances.size()),
            reference.num_instances);
  EXPECT_EQ(segmentation.presence, reference.presence);
  for (int i = 0; i < reference.num_instances; ++i) {
    const SegmentedInstance& instance = segmentation.instances[i];
    EXPECT_EQ(instance.score, reference.scores[i]);
    ASSERT_EQ(instance.mask_logits.rows(), reference.mask_height);
    ASSERT_EQ(instance.mask_logits.cols(), reference.mask_width);
    EXPECT_EQ(instance.mask_logits(reference.mask_height - 1, 0),
              reference.mask_logits[(i * reference.mask_height +
                                     reference.mask_height - 1) *
                                    reference.mask_width]);
  }
}

}  // namespace
}  // namespace vggt_slam
