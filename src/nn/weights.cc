#include "weights.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>
#include <map>
#include <sstream>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam::nn {
namespace {

constexpr size_t kMaxListed = 5;

std::string ShapeString(const std::vector<int64_t>& shape) {
  std::string text;
  for (size_t i = 0; i < shape.size(); ++i) {
    text += (i ? "x" : "") + std::to_string(shape[i]);
  }
  return shape.empty() ? "scalar" : text;
}

// "n kind (a, b, c, ...)" for the first few offenders.
void AppendProblems(const std::string& kind,
                    const std::vector<std::string>& items,
                    std::ostringstream* out) {
  if (items.empty()) return;
  if (out->tellp() > 0) *out << "; ";
  *out << items.size() << " " << kind << " (";
  for (size_t i = 0; i < std::min(items.size(), kMaxListed); ++i) {
    *out << (i ? ", " : "") << items[i];
  }
  if (items.size() > kMaxListed) *out << ", ...";
  *out << ")";
}

bool IsFloating(DType dtype) {
  return dtype == DType::kF32 || dtype == DType::kF16 || dtype == DType::kBF16;
}

at::ScalarType ToScalarType(DType dtype) {
  switch (dtype) {
    case DType::kF32:
      return at::kFloat;
    case DType::kF16:
      return at::kHalf;
    case DType::kBF16:
      return at::kBFloat16;
    default:
      VGGT_SLAM_CHECK(false, "not a floating dtype: " << DTypeName(dtype));
  }
  return at::kFloat;
}

bool IsIgnored(const std::string& name,
               const std::vector<std::string>& ignored_prefixes) {
  for (const std::string& prefix : ignored_prefixes) {
    if (StartsWith(name, prefix)) return true;
  }
  return false;
}

}  // namespace

void ValidateCheckpoint(const ParamList& params,
                        const TensorSource& file,
                        const std::vector<std::string>& ignored_prefixes,
                        const std::string& model_name) {
  std::vector<std::string> missing, wrong_shape, wrong_dtype, unexpected;
  std::map<std::string, const ParamSlot*> expected;
  for (const ParamSlot& slot : params) {
    expected[slot.name] = &slot;
    if (!file.Contains(slot.name)) {
      missing.push_back(slot.name);
      continue;
    }
    const TensorView& view = file.Get(slot.name);
    if (view.shape != slot.shape) {
      wrong_shape.push_back(slot.name + ": file " + ShapeString(view.shape) +
                            ", model " + ShapeString(slot.shape));
    }
    if (!IsFloating(view.dtype)) {
      wrong_dtype.push_back(slot.name + ": " + DTypeName(view.dtype));
    }
  }
  for (const std::string& name : file.names()) {
    if (!expected.count(name) && !IsIgnored(name, ignored_prefixes)) {
      unexpected.push_back(name);
    }
  }
  std::ostringstream problems;
  AppendProblems("missing", missing, &problems);
  AppendProblems("with the wrong shape", wrong_shape, &problems);
  AppendProblems("not F32/F16/BF16", wrong_dtype, &problems);
  AppendProblems("unexpected", unexpected, &problems);
  if (problems.tellp() > 0) {
    VGGT_SLAM_THROW_INPUT(file.path().string()
                          << " does not match the model config '" << model_name
                          << "': " << problems.str());
  }
}

LoadStats LoadCheckpoint(const ParamList& params,
                         const std::shared_ptr<const TensorSource>& file,
                         const std::vector<std::string>& ignored_prefixes,
                         const std::string& model_name,
                         const PlacementFn& placement) {
  ValidateCheckpoint(params, *file, ignored_prefixes, model_name);
  LoadStats stats;
  for (const ParamSlot& slot : params) {
    const TensorView& view = file->Get(slot.name);
    const Placement target = placement(slot);
    const at::ScalarType file_type = ToScalarType(view.dtype);
    void* data = const_cast<std::byte*>(view.data);
    const bool aligned =
        reinterpret_cast<uintptr_t>(data) % DTypeSize(view.dtype) == 0;
    ++stats.num_tensors;
    if (file_type == target.dtype && target.device.is_cpu() && aligned) {
      // The deleter holds a reference to the file, so the mapping lives as
      // long as any view into it.
      *slot.tensor = at::from_blob(
          data,
          view.shape,
          [keep_alive = file](void*) mutable { keep_alive.reset(); },
          at::TensorOptions().dtype(file_type));
      ++stats.num_zero_copy;
      continue;
    }
    at::Tensor source;
    if (aligned) {
      source =
          at::from_blob(data, view.shape, at::TensorOptions().dtype(file_type));
    } else {
      source = at::empty(view.shape, at::TensorOptions().dtype(file_type));
      std::memcpy(source.data_ptr(), view.data, view.num_bytes);
    }
    *slot.tensor = source.to(target.device, target.dtype, false, true);
    stats.bytes_copied += slot.tensor->nbytes();
  }
  return stats;
}

void InitRandomWeights(const ParamList& params,
                       uint64_t seed,
                       double layer_scale,
                       const PlacementFn& placement) {
  at::Generator generator = at::detail::createCPUGenerator(seed);
  for (const ParamSlot& slot : params) {
    const Placement target = placement(slot);
    at::Tensor value = at::empty(slot.shape, at::kFloat);
    const std::string& name = slot.name;
    if (EndsWith(name, ".gamma")) {
      value.fill_(layer_scale);
    } else if (EndsWith(name, ".bias")) {
      value.zero_();
    } else if (slot.low_precision_ok) {
      // Linear/Conv weight: uniform in +-1/sqrt(fan_in).
      const int64_t fan_in =
          value.numel() / std::max<int64_t>(slot.shape[0], 1);
      const double bound = 1.0 / std::sqrt(static_cast<double>(fan_in));
      value.uniform_(-bound, bound, generator);
    } else if (slot.shape.size() == 1) {
      value.fill_(1.0);  // LayerNorm weight
    } else {
      value.normal_(0.0, 0.02, generator);  // learned tokens
    }
    *slot.tensor = value.to(target.device, target.dtype);
  }
}

void RequireCheckpointFile(const std::filesystem::path& path,
                           const std::string& model,
                           const std::string& flag,
                           const std::string& file_name,
                           const std::string& url) {
  if (path.empty()) {
    VGGT_SLAM_THROW_INPUT(model << " needs a checkpoint (" << flag
                                << "): " << file_name << " from " << url);
  }
  if (!std::filesystem::is_regular_file(path)) {
    VGGT_SLAM_THROW_INPUT(flag << " " << path.string()
                               << " is not an existing file");
  }
}

}  // namespace vggt_slam::nn
