// libFuzzer target for the safetensors parser: any input must either parse
// into views that lie inside the buffer or throw InputError. ASan checks the
// bounds when every byte of every view is read; any other exception (an
// InternalError) escapes and is reported as a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using vggt_slam::SafetensorsFile;
  std::shared_ptr<const SafetensorsFile> file;
  try {
    file = SafetensorsFile::FromBuffer(
        std::string(reinterpret_cast<const char*>(data), size), "fuzz");
  } catch (const vggt_slam::InputError&) {
    return 0;
  }
  size_t total = 0;
  // Volatile so that the reads below are not optimised away.
  static volatile unsigned checksum = 0;
  for (const std::string& name : file->names()) {
    const vggt_slam::TensorView& view = file->Get(name);
    if (view.num_bytes != static_cast<size_t>(view.NumElements()) *
                              vggt_slam::DTypeSize(view.dtype)) {
      __builtin_trap();
    }
    for (size_t i = 0; i < view.num_bytes; ++i) {
      checksum = checksum + std::to_integer<unsigned>(view.data[i]);
    }
    total += view.num_bytes;
  }
  // The tensors tile the data block, which ends where the buffer ends.
  if (total > size) __builtin_trap();
  return 0;
}
