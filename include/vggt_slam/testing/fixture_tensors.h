// The project's own parity fixtures (tests/fixtures/<set>/): reference
// tensors split over several safetensors files so that no committed file
// grows past 2 MB (make_fixtures.py writes <stem>.safetensors and
// <stem>.<part>.safetensors). Header-only: test programs that include it link
// vggt_slam::tensorio.
#pragma once

#include <algorithm>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam::testing {

// SourceDir()/tests/fixtures/<set>/<name>.
inline std::filesystem::path RepoFixture(const std::string& set,
                                         const std::string& name) {
  return SourceDir() / "tests/fixtures" / set / name;
}

// Every tensor of <stem>.safetensors and <stem>.*.safetensors in one folder,
// as one source (names are unique across the parts).
class FixtureTensors final : public TensorSource {
 public:
  // `first`: <folder>/<stem>.safetensors. Throws InputError when it or a
  // part is unreadable, or when two parts hold the same name.
  explicit FixtureTensors(const std::filesystem::path& first) : path_(first) {
    const std::string stem = first.stem().string();
    std::vector<std::filesystem::path> paths{first};
    for (const auto& entry :
         std::filesystem::directory_iterator(first.parent_path())) {
      const std::string name = entry.path().filename().string();
      if (entry.path().extension() == ".safetensors" &&
          name.rfind(stem + ".", 0) == 0 && entry.path() != first) {
        paths.push_back(entry.path());
      }
    }
    std::sort(paths.begin() + 1, paths.end());
    for (const auto& path : paths) {
      const auto part = SafetensorsFile::Open(path);
      for (const std::string& name : part->names()) {
        if (Contains(name)) {
          VGGT_SLAM_THROW_INPUT(path.string()
                                << ": " << name << " is in another part too");
        }
        names_.push_back(name);
      }
      parts_.push_back(part);
    }
  }

  const std::filesystem::path& path() const override { return path_; }
  const std::vector<std::string>& names() const override { return names_; }
  bool Contains(const std::string& name) const override {
    return Part(name) != nullptr;
  }
  const TensorView& Get(const std::string& name) const override {
    const SafetensorsFile* part = Part(name);
    if (part == nullptr) {
      VGGT_SLAM_THROW_INPUT(path_.string()
                            << " and its parts: no tensor " << name);
    }
    return part->Get(name);
  }

 private:
  const SafetensorsFile* Part(const std::string& name) const {
    for (const auto& part : parts_) {
      if (part->Contains(name)) return part.get();
    }
    return nullptr;
  }

  std::filesystem::path path_;
  std::vector<std::shared_ptr<const SafetensorsFile>> parts_;
  std::vector<std::string> names_;
};

}  // namespace vggt_slam::testing
