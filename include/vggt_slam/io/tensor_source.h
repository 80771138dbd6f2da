// Named tensors read from a file, whatever its format: the types shared by the
// safetensors reader (safetensors.h) and the PyTorch checkpoint reader
// (torch_checkpoint.h), so that model loaders accept either.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace vggt_slam {

// kC64: complex64, (real, imaginary) float32 pairs; checkpoints hold such
// buffers (e.g. SAM 3's RoPE tables), which loaders skip or recompute.
enum class DType {
  kF64,
  kF32,
  kF16,
  kBF16,
  kI64,
  kI32,
  kI16,
  kI8,
  kU8,
  kBool,
  kC64
};

// "F32" <-> DType::kF32 etc. (the safetensors names); ParseDType throws
// InputError on unknown names.
DType ParseDType(const std::string& name);
const char* DTypeName(DType dtype);
size_t DTypeSize(DType dtype);

// A read-only view of one C-contiguous little-endian tensor (owned by the
// source it came from). `data` is aligned to the dtype size when the writer
// aligned it (the safetensors library, WriteSafetensors and torch.save do); a
// hand-made file may place a tensor at any byte offset.
struct TensorView {
  DType dtype = DType::kF32;
  std::vector<int64_t> shape;
  const std::byte* data = nullptr;
  size_t num_bytes = 0;

  int64_t NumElements() const;
};

// A tensor that owns its bytes (C-contiguous, little-endian).
struct NamedTensor {
  std::string name;
  DType dtype = DType::kF32;
  std::vector<int64_t> shape;
  std::vector<std::byte> bytes;
};

// A read-only collection of named tensors.
class TensorSource {
 public:
  virtual ~TensorSource() = default;
  // The file the tensors came from (or the label of an in-memory buffer).
  virtual const std::filesystem::path& path() const = 0;
  // Tensor names in the source's order.
  virtual const std::vector<std::string>& names() const = 0;
  virtual bool Contains(const std::string& name) const = 0;
  // Throws InputError naming the file when `name` is absent.
  virtual const TensorView& Get(const std::string& name) const = 0;
};

// Opens a safetensors file or a PyTorch checkpoint (torch.save zip format,
// .pt/.pth/.ckpt), chosen by the file's first bytes, not its extension.
// Throws InputError on unreadable or malformed files.
std::shared_ptr<const TensorSource> OpenTensorFile(
    const std::filesystem::path& path);

}  // namespace vggt_slam
