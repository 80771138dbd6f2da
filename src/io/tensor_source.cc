#include "vggt_slam/io/tensor_source.h"

#include <array>
#include <fstream>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/io/torch_checkpoint.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace {

struct DTypeInfo {
  DType dtype;
  const char* name;
  size_t size;
};
constexpr std::array<DTypeInfo, 11> kDTypes = {{{DType::kF64, "F64", 8},
                                                {DType::kF32, "F32", 4},
                                                {DType::kF16, "F16", 2},
                                                {DType::kBF16, "BF16", 2},
                                                {DType::kI64, "I64", 8},
                                                {DType::kI32, "I32", 4},
                                                {DType::kI16, "I16", 2},
                                                {DType::kI8, "I8", 1},
                                                {DType::kU8, "U8", 1},
                                                {DType::kBool, "BOOL", 1},
                                                {DType::kC64, "C64", 8}}};

const DTypeInfo& Info(DType dtype) {
  for (const DTypeInfo& info : kDTypes) {
    if (info.dtype == dtype) return info;
  }
  VGGT_SLAM_CHECK(false, "unhandled dtype " << static_cast<int>(dtype));
}

}  // namespace

DType ParseDType(const std::string& name) {
  for (const DTypeInfo& info : kDTypes) {
    if (name == info.name) return info.dtype;
  }
  std::string valid;
  for (const DTypeInfo& info : kDTypes) {
    valid += valid.empty() ? "" : ", ";
    valid += info.name;
  }
  VGGT_SLAM_THROW_INPUT("unknown dtype '" << name << "' (valid: " << valid
                                          << ")");
}

const char* DTypeName(DType dtype) { return Info(dtype).name; }

size_t DTypeSize(DType dtype) { return Info(dtype).size; }

int64_t TensorView::NumElements() const {
  int64_t count = 1;
  for (int64_t dim : shape) count *= dim;
  return count;
}

std::shared_ptr<const TensorSource> OpenTensorFile(
    const std::filesystem::path& path) {
  RequireFile(path, "tensor file");
  std::array<char, 4> magic{};
  std::ifstream in(path, std::ios::binary);
  in.read(magic.data(), magic.size());
  // torch.save's zip starts with a local file header; anything else is left
  // to the safetensors parser, whose errors say what a valid file looks like.
  if (in.gcount() == 4 && magic == std::array<char, 4>{'P', 'K', 3, 4}) {
    return TorchCheckpoint::Open(path);
  }
  return SafetensorsFile::Open(path);
}

}  // namespace vggt_slam
