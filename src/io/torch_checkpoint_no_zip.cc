// Stands in for torch_checkpoint_zip.cc in builds without libzip (an nn-only
// build on a bare GPU machine): the zip container of torch.save files cannot
// be opened there, so .pt/.ckpt files are refused with what to do instead.
#include "vggt_slam/io/torch_checkpoint.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam {

std::shared_ptr<const TorchCheckpoint> TorchCheckpoint::Open(
    const std::filesystem::path& path) {
  return FromBuffer({}, path.string());
}

std::shared_ptr<const TorchCheckpoint> TorchCheckpoint::FromBuffer(
    const std::string&, const std::string& label) {
  VGGT_SLAM_THROW_INPUT(label << ": this build has no libzip, so torch.save "
                                 "(.pt/.ckpt) files cannot be read; rebuild "
                                 "with libzip-dev or convert the file to "
                                 "safetensors");
}

}  // namespace vggt_slam
