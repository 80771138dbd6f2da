// libFuzzer target for the PyTorch checkpoint reader. An input starting with
// "PK" is read as a whole zip archive; anything else is data.pkl alone, with
// every storage record it asks for (up to 1 MiB) made up on the spot, so that
// the fuzzer reaches tensor geometry without having to build zips. Any input
// must either load into views inside their buffers or throw InputError.
#include <cstddef>
#include <cstdint>
#include <string>

#include "vggt_slam/io/torch_checkpoint.h"
#include "vggt_slam/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using vggt_slam::TorchCheckpoint;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  std::shared_ptr<const TorchCheckpoint> checkpoint;
  try {
    if (bytes.compare(0, 2, "PK") == 0) {
      checkpoint = TorchCheckpoint::FromBuffer(bytes, "fuzz.pt");
    } else {
      checkpoint = TorchCheckpoint::FromPickle(
          bytes,
          [](const std::string& key, uint64_t num_bytes) {
            if (num_bytes > (uint64_t{1} << 20)) {
              throw vggt_slam::InputError("record " + key + " too large");
            }
            std::string record(num_bytes, '\0');
            for (size_t i = 0; i < record.size(); ++i) {
              record[i] = static_cast<char>(i * 31 + key.size());
            }
            return record;
          },
          "fuzz.pkl");
    }
  } catch (const vggt_slam::InputError&) {
    return 0;
  }
  // Volatile so that the reads below are not optimised away.
  static volatile unsigned checksum = 0;
  for (const std::string& name : checkpoint->names()) {
    const vggt_slam::TensorView& view = checkpoint->Get(name);
    if (view.num_bytes != static_cast<size_t>(view.NumElements()) *
                              vggt_slam::DTypeSize(view.dtype)) {
      __builtin_trap();
    }
    for (size_t i = 0; i < view.num_bytes; ++i) {
      checksum = checksum + std::to_integer<unsigned>(view.data[i]);
    }
  }
  return 0;
}
