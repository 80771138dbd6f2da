// The safetensors tensor-file format (https://github.com/huggingface/safetensors):
// 8-byte little-endian header length N, N bytes of UTF-8 JSON
// {name: {"dtype", "shape", "data_offsets": [begin, end]}, "__metadata__": {...}},
// then the raw little-endian C-contiguous data block.
//
// Reading memory-maps the file and hands out views into it without copying.
// The parser is safe on hostile files: every inconsistency is an InputError
// naming the file and the offending tensor, never a crash.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace vggt_slam {

enum class DType { kF64, kF32, kF16, kBF16, kI64, kI32, kI16, kI8, kU8, kBool };

// "F32" <-> DType::kF32 etc.; ParseDType throws InputError on unknown names.
DType ParseDType(const std::string& name);
const char* DTypeName(DType dtype);
size_t DTypeSize(DType dtype);

// A read-only view of one tensor's bytes (owned by the file it came from).
struct TensorView {
  DType dtype = DType::kF32;
  std::vector<int64_t> shape;
  const std::byte* data = nullptr;
  size_t num_bytes = 0;

  int64_t NumElements() const;
};

class SafetensorsFile {
 public:
  // Maps and validates `path`. Throws InputError on any malformed content.
  static std::shared_ptr<const SafetensorsFile> Open(
      const std::filesystem::path& path);
  // Parses an in-memory buffer (used by the fuzz target and tests); the
  // buffer is copied.
  static std::shared_ptr<const SafetensorsFile> FromBuffer(
      const std::string& bytes,
      const std::string& label);

  ~SafetensorsFile();
  SafetensorsFile(const SafetensorsFile&) = delete;
  SafetensorsFile& operator=(const SafetensorsFile&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // Tensor names in file order (sorted by data offset).
  const std::vector<std::string>& names() const { return names_; }
  bool Contains(const std::string& name) const;
  // Throws InputError naming the file when `name` is absent.
  const TensorView& Get(const std::string& name) const;
  const std::map<std::string, std::string>& metadata() const {
    return metadata_;
  }

 private:
  SafetensorsFile() = default;
  void Parse(const std::string& label);

  std::filesystem::path path_;
  const std::byte* mapped_ = nullptr;  // whole file (mmap or owned buffer)
  size_t mapped_size_ = 0;
  bool owns_buffer_ = false;
  std::vector<std::string> names_;
  std::map<std::string, TensorView> tensors_;
  std::map<std::string, std::string> metadata_;
};

// A tensor to write: name, dtype, shape and its bytes (C-contiguous, LE).
struct NamedTensor {
  std::string name;
  DType dtype = DType::kF32;
  std::vector<int64_t> shape;
  std::vector<std::byte> bytes;
};

// Writes a safetensors file atomically (temporary name, then rename).
void WriteSafetensors(const std::filesystem::path& path,
                      const std::vector<NamedTensor>& tensors,
                      const std::map<std::string, std::string>& metadata = {});

}  // namespace vggt_slam
