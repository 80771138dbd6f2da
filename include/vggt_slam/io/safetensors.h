// The safetensors tensor-file format
// (https://github.com/huggingface/safetensors): 8-byte little-endian header
// length N, N bytes of UTF-8 JSON {name: {"dtype", "shape", "data_offsets":
// [begin, end]}, "__metadata__": {...}}, then the raw little-endian
// C-contiguous data block.
//
// Reading memory-maps the file and hands out views into it without copying.
// The parser is safe on hostile files: every inconsistency is an InputError
// naming the file and the offending tensor, never a crash. Validation follows
// the reference implementation: the header is at most 100 MB of UTF-8 JSON
// starting with '{', names are unique, `__metadata__` maps strings to
// strings, every tensor has exactly "dtype", "shape" and "data_offsets", and
// the tensors tile the data block exactly (no overlap, no gap, no trailing
// bytes), so that no byte of the file is unaccounted for.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/io/tensor_source.h"

namespace vggt_slam {

class SafetensorsFile final : public TensorSource {
 public:
  // Maps and validates `path`. Throws InputError on any malformed content.
  static std::shared_ptr<const SafetensorsFile> Open(
      const std::filesystem::path& path);
  // Parses an in-memory buffer (used by the fuzz target and tests); the
  // buffer is copied. `label` stands for the file name in error messages.
  static std::shared_ptr<const SafetensorsFile> FromBuffer(
      const std::string& bytes, const std::string& label);

  ~SafetensorsFile() override;
  SafetensorsFile(const SafetensorsFile&) = delete;
  SafetensorsFile& operator=(const SafetensorsFile&) = delete;

  const std::filesystem::path& path() const override { return path_; }
  // Tensor names in file order (sorted by data offset).
  const std::vector<std::string>& names() const override { return names_; }
  bool Contains(const std::string& name) const override;
  // Throws InputError naming the file when `name` is absent.
  const TensorView& Get(const std::string& name) const override;
  const std::map<std::string, std::string>& metadata() const {
    return metadata_;
  }

 private:
  SafetensorsFile() = default;
  void Parse(const std::string& label);

  std::filesystem::path path_;
  const std::byte* mapped_ = nullptr;  // whole file (mmap or buffer_)
  size_t mapped_size_ = 0;
  bool is_mapped_ = false;         // mapped_ came from mmap
  std::vector<std::byte> buffer_;  // owned copy for FromBuffer
  std::vector<std::string> names_;
  std::map<std::string, TensorView> tensors_;
  std::map<std::string, std::string> metadata_;
};

// Writes a safetensors file atomically (temporary name, then rename). The
// header is padded with spaces to a multiple of 8 bytes and the tensors are
// laid out by decreasing dtype size (stable), so every tensor is aligned to
// its dtype when the file is mapped. Throws InputError on duplicate or
// reserved names and when a tensor's byte count does not match its shape.
void WriteSafetensors(const std::filesystem::path& path,
                      const std::vector<NamedTensor>& tensors,
                      const std::map<std::string, std::string>& metadata = {});

}  // namespace vggt_slam
