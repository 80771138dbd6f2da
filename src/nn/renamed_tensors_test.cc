#include "renamed_tensors.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>

#include "vggt_slam/util/error.h"

namespace vggt_slam::nn {
namespace {

// An in-memory source whose tensors are one float each, the i-th holding i.
class FakeSource final : public TensorSource {
 public:
  explicit FakeSource(std::vector<std::string> names)
      : names_(std::move(names)), values_(names_.size()) {
    for (size_t i = 0; i < names_.size(); ++i) {
      values_[i] = static_cast<float>(i);
      TensorView view;
      view.shape = {1};
      view.data = reinterpret_cast<const std::byte*>(&values_[i]);
      view.num_bytes = sizeof(float);
      views_.push_back(view);
    }
  }
  const std::filesystem::path& path() const override { return path_; }
  const std::vector<std::string>& names() const override { return names_; }
  bool Contains(const std::string& name) const override {
    return std::find(names_.begin(), names_.end(), name) != names_.end();
  }
  const TensorView& Get(const std::string& name) const override {
    const auto it = std::find(names_.begin(), names_.end(), name);
    if (it == names_.end()) VGGT_SLAM_THROW_INPUT("fake.pt: no " << name);
    return views_[it - names_.begin()];
  }

 private:
  std::filesystem::path path_ = "fake.pt";
  std::vector<std::string> names_;
  std::vector<float> values_;
  std::vector<TensorView> views_;
};

float Value(const TensorSource& source, const std::string& name) {
  return *reinterpret_cast<const float*>(source.Get(name).data);
}

TEST(RenamedTensorsTest, RenamesAndHidesWithoutCopying) {
  const auto file = std::make_shared<const FakeSource>(
      std::vector<std::string>{"model.a", "model.tracker.b", "model.c"});
  EXPECT_TRUE(AllNamesStartWith(*file, "model."));
  EXPECT_FALSE(AllNamesStartWith(*file, "model.a"));
  EXPECT_FALSE(AllNamesStartWith(FakeSource({}), "model."));
  const RenamedTensors renamed(
      file,
      [](const std::string& n) {
        return n.find("tracker") == std::string::npos ? n.substr(6) : "";
      },
      "unwrapped");
  EXPECT_EQ(renamed.names(), (std::vector<std::string>{"a", "c"}));
  EXPECT_TRUE(renamed.Contains("c"));
  EXPECT_FALSE(renamed.Contains("model.c"));
  EXPECT_EQ(Value(renamed, "c"), 2.0f);
  EXPECT_EQ(renamed.Get("a").data, file->Get("model.a").data);
  EXPECT_EQ(renamed.path(), "fake.pt");
  EXPECT_THROW(renamed.Get("tracker.b"), InputError);
  EXPECT_THROW(renamed.Get("model.a"), InputError);
}

TEST(RenamedTensorsTest, RefusesTwoEntriesUnderOneName) {
  const auto file = std::make_shared<const FakeSource>(
      std::vector<std::string>{"module.x", "x"});
  try {
    RenamedTensors(
        file,
        [](const std::string& n) { return n.substr(n.rfind('.') + 1); },
        "'module.' is removed");
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what())
                  .find("fake.pt: two entries are both 'x' once 'module.' is "
                        "removed"),
              std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace vggt_slam::nn
