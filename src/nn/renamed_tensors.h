// A checkpoint seen under other names: the official loaders' key clean-ups
// (wrapper dicts, "module." prefixes, entries of other models) applied
// without copying a tensor.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/io/tensor_source.h"

namespace vggt_slam::nn {

class RenamedTensors final : public TensorSource {
 public:
  // `rename` maps each of the file's names to the name it is seen under, or
  // to "" to hide the entry. Throws InputError naming the file when two
  // entries get the same name (`why` says which clean-up did it).
  RenamedTensors(std::shared_ptr<const TensorSource> file,
                 const std::function<std::string(const std::string&)>& rename,
                 const std::string& why);

  const std::filesystem::path& path() const override { return file_->path(); }
  const std::vector<std::string>& names() const override { return names_; }
  bool Contains(const std::string& name) const override;
  // Throws InputError naming the file for a hidden or unknown name.
  const TensorView& Get(const std::string& name) const override;

 private:
  std::shared_ptr<const TensorSource> file_;
  std::vector<std::string> names_;
  std::map<std::string, std::string> original_;
};

// Whether the file has entries and all of them start with `prefix` (a
// wrapper dict of the checkpoint, e.g. "model.").
bool AllNamesStartWith(const TensorSource& file, const std::string& prefix);

}  // namespace vggt_slam::nn
