#include "vggt_slam/nn/salad.h"

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <cstring>

#include "salad_model.h"
#include "torch_device.h"
#include "vggt_slam/io/tensor_source.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"
#include "weights.h"

namespace vggt_slam {

bool SaladOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(batch_size >= 1, batch_size, ">= 1");
  VGGT_SLAM_CHECK_OPTION(num_threads >= 0, num_threads, ">= 0 (0: default)");
  return true;
}

struct SaladPredictor::Impl {
  SaladOptions options;
  SaladConfig config;
  std::filesystem::path weights_path;
  nn::TorchPlacement placement;
  std::unique_ptr<nn::SaladModel> model;
};

SaladPredictor::SaladPredictor(const SaladOptions& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("SALAD options: " << why);
  Impl& impl = *impl_;
  impl.options = options;
  impl.config = LoadSaladConfigOrDefault(options.model_config);
  nn::RequireCheckpointFile(options.model_path,
                            "SALAD",
                            "--retrieval_model_path",
                            impl.config.weights.file_name,
                            impl.config.weights.url);
  impl.weights_path = options.model_path;
  if (options.num_threads > 0) at::set_num_threads(options.num_threads);
  impl.placement = nn::ResolvePlacement(options.device, options.precision);
  impl.model = std::make_unique<nn::SaladModel>(impl.config);
  const std::shared_ptr<const TensorSource> file =
      OpenTensorFile(impl.weights_path);
  const nn::LoadStats stats =
      nn::LoadCheckpoint(impl.model->params(),
                         file,
                         impl.config.ignored_weight_prefixes,
                         impl.config.name,
                         nn::SaladPlacement(impl.placement.compute_dtype,
                                            impl.placement.torch_device));
  LogVerbose("SALAD '" + impl.config.name + "' from " +
             impl.weights_path.string() + ": " +
             std::to_string(stats.num_tensors) + " tensors, " +
             std::to_string(stats.num_zero_copy) + " mapped without copy, " +
             std::to_string(stats.bytes_copied >> 20) + " MiB converted; " +
             Summary());
}

SaladPredictor::~SaladPredictor() = default;

const SaladConfig& SaladPredictor::config() const { return impl_->config; }
ComputeDevice SaladPredictor::device() const { return impl_->placement.device; }
Precision SaladPredictor::precision() const {
  return impl_->placement.precision;
}
const std::filesystem::path& SaladPredictor::weights_path() const {
  return impl_->weights_path;
}

std::string SaladPredictor::Summary() const {
  return impl_->config.name + ", " + ComputeDeviceName(device()) + ", " +
         PrecisionName(precision());
}

SaladDescriptors SaladPredictor::Describe(
    const std::vector<ImageU8>& images) const {
  const SaladConfig& config = impl_->config;
  return DescribePreprocessed(
      SaladPreprocess(images, config.input_height, config.input_width));
}

SaladDescriptors SaladPredictor::DescribePreprocessed(
    const ImageBatch& inputs) const {
  const Impl& impl = *impl_;
  const int patch = impl.config.backbone.patch_size;
  const int64_t num_patches =
      static_cast<int64_t>(inputs.height / patch) * (inputs.width / patch);
  if (inputs.num_images <= 0 || inputs.height % patch != 0 ||
      inputs.width % patch != 0 ||
      num_patches <= impl.config.aggregator.num_clusters ||
      inputs.pixels.size() != inputs.FrameSize() * inputs.num_images) {
    VGGT_SLAM_THROW_INPUT(
        "SALAD needs >= 1 image of 3 x H x W values with H and W multiples of "
        << patch << " and more than " << impl.config.aggregator.num_clusters
        << " patches; got " << inputs.num_images << " of " << inputs.height
        << "x" << inputs.width);
  }
  c10::InferenceMode guard;
  const at::Tensor all =
      at::from_blob(const_cast<float*>(inputs.pixels.data()),
                    {inputs.num_images, 3, inputs.height, inputs.width},
                    at::TensorOptions().dtype(at::kFloat));
  const int dim = impl.config.descriptor_dim();
  SaladDescriptors descriptors;
  descriptors.reserve(inputs.num_images);
  for (int begin = 0; begin < inputs.num_images;
       begin += impl.options.batch_size) {
    const int count =
        std::min(impl.options.batch_size, inputs.num_images - begin);
    const at::Tensor batch = all.narrow(0, begin, count)
                                 .to(impl.placement.torch_device,
                                     at::kFloat,
                                     /*non_blocking=*/false,
                                     /*copy=*/false);
    const at::Tensor out =
        impl.model->Forward(batch).to(at::kCPU, at::kFloat).contiguous();
    VGGT_SLAM_CHECK(out.size(0) == count && out.size(1) == dim,
                    "SALAD output " << out.sizes());
    const float* data = out.data_ptr<float>();
    for (int i = 0; i < count; ++i) {
      descriptors.emplace_back(data + static_cast<size_t>(i) * dim,
                               data + static_cast<size_t>(i + 1) * dim);
    }
  }
  return descriptors;
}

}  // namespace vggt_slam
