// Reader for PyTorch checkpoints in the zip format that torch.save writes
// since 1.6 (.pt, .pth, and Lightning .ckpt, which is the same container).
//
// The archive holds one folder with `data.pkl` (a pickle of the saved object)
// and `data/<key>` records with the raw little-endian bytes of each storage.
// The pickle is read by a restricted unpickler that never executes anything:
// it builds dicts, OrderedDicts, lists, tuples, numbers, strings and tensors;
// the only globals it gives meaning to are torch._utils._rebuild_tensor_v2,
// _rebuild_parameter(_with_state), torch._tensor._rebuild_from_type_v2, the
// torch.*Storage types and collections.OrderedDict. Any other global (for
// example os.system) becomes an inert placeholder object, and calling it
// yields another placeholder. Stack, memo, mark and nesting sizes are
// bounded, so hostile files end in an InputError, never a crash.
//
// The tensors are taken from obj["state_dict"] when the top-level object is
// a dict with such a dict entry (Lightning), else from the top-level dict
// (plain torch.save(model.state_dict())). Nested dicts are flattened with '.'
// ({"a": {"b": t}} gives "a.b"); entries that are neither tensors nor dicts
// (numbers, strings, placeholders) are listed in skipped(). Every tensor is
// C-contiguous in the result: a strided tensor is copied into contiguous
// order, a contiguous one is a view into its storage's bytes.
#pragma once

#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/io/tensor_source.h"

namespace vggt_slam {

class TorchCheckpoint final : public TensorSource {
 public:
  // Returns the bytes of storage record `key` (archive entry data/<key>).
  // `num_bytes` is the size the pickle declares; a reader throws InputError
  // when the record is missing or has another size, before allocating.
  using RecordReader =
      std::function<std::string(const std::string& key, uint64_t num_bytes)>;

  // The largest data.pkl accepted. A real state_dict pickle (VGGT-1B: about
  // 1800 tensors) is far smaller.
  static constexpr size_t kMaxPickleBytes = size_t{64} << 20;

  // Reads and validates the checkpoint at `path`. Throws InputError on a
  // file that is not a torch zip checkpoint (and on any file in a build
  // without libzip), a damaged archive (truncation,
  // CRC mismatch), a malformed pickle or out-of-range tensor geometry.
  static std::shared_ptr<const TorchCheckpoint> Open(
      const std::filesystem::path& path);
  // The same for a zip archive in memory; `label` names it in errors.
  static std::shared_ptr<const TorchCheckpoint> FromBuffer(
      const std::string& zip_bytes, const std::string& label);
  // The pickle stage alone: `pickle` is the content of data.pkl and
  // `records` supplies the storages (used by tests and the fuzz target).
  static std::shared_ptr<const TorchCheckpoint> FromPickle(
      const std::string& pickle,
      const RecordReader& records,
      const std::string& label);

  TorchCheckpoint(const TorchCheckpoint&) = delete;
  TorchCheckpoint& operator=(const TorchCheckpoint&) = delete;

  const std::filesystem::path& path() const override { return path_; }
  // Tensor names in the state dict's order.
  const std::vector<std::string>& names() const override { return names_; }
  bool Contains(const std::string& name) const override;
  // Throws InputError naming the file when `name` is absent.
  const TensorView& Get(const std::string& name) const override;
  // State-dict entries that are not tensors, each as "name (what it is)".
  const std::vector<std::string>& skipped() const { return skipped_; }
  // Whether the tensors came from a "state_dict" entry (Lightning layout).
  bool used_state_dict_entry() const { return used_state_dict_entry_; }

 private:
  TorchCheckpoint() = default;
  void Load(const std::string& pickle, const RecordReader& records);

  std::filesystem::path path_;
  std::vector<std::string> names_;
  std::map<std::string, TensorView> tensors_;
  std::vector<std::string> skipped_;
  bool used_state_dict_entry_ = false;
  // Storage bytes and contiguous copies; a deque keeps every buffer (and so
  // every view's data pointer) in place as more are added.
  std::deque<std::string> buffers_;
};

}  // namespace vggt_slam
