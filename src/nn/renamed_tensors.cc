#include "renamed_tensors.h"

#include <algorithm>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam::nn {

RenamedTensors::RenamedTensors(
    std::shared_ptr<const TensorSource> file,
    const std::function<std::string(const std::string&)>& rename,
    const std::string& why)
    : file_(std::move(file)) {
  for (const std::string& original : file_->names()) {
    const std::string name = rename(original);
    if (name.empty()) continue;
    if (!original_.emplace(name, original).second) {
      VGGT_SLAM_THROW_INPUT(file_->path().string() << ": two entries are both '"
                                                   << name << "' once " << why);
    }
    names_.push_back(name);
  }
}

bool RenamedTensors::Contains(const std::string& name) const {
  return original_.count(name) > 0;
}

const TensorView& RenamedTensors::Get(const std::string& name) const {
  const auto it = original_.find(name);
  if (it == original_.end()) {
    VGGT_SLAM_THROW_INPUT(file_->path().string()
                          << ": no tensor '" << name << "'");
  }
  return file_->Get(it->second);
}

bool AllNamesStartWith(const TensorSource& file, const std::string& prefix) {
  const std::vector<std::string>& names = file.names();
  return !names.empty() &&
         std::all_of(names.begin(), names.end(), [&](const std::string& n) {
           return StartsWith(n, prefix);
         });
}

}  // namespace vggt_slam::nn
