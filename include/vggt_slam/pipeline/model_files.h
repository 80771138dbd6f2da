// The model files a run used, by content: report.json lists them, the resume
// fingerprint includes them, and `reconstruct --options_from` refuses to
// rerun with a file whose content differs from the recorded one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace vggt_slam {

struct ModelFile {
  std::string role;  // "vggt_weights", "vggt_config", "salad_weights", ...
  std::filesystem::path path;
  uint64_t bytes = 0;
  std::string sha256;  // 64 lower-case hex digits
};

// The SHA-256 of a file's bytes in lower-case hex (OpenSSL's streaming
// digest; about 2 s for VGGT-1B's 5 GB). Throws InputError naming the file
// when it cannot be read.
std::string Sha256OfFile(const std::filesystem::path& path);

ModelFile DescribeModelFile(const std::string& role,
                            const std::filesystem::path& path);

// Throws InputError, naming `source`, the role and both digests, when a
// recorded role is missing from `used` or has other content. Roles only in
// `used` are fine (a model added by an explicit flag).
void CheckSameModelFiles(const std::vector<ModelFile>& used,
                         const std::vector<ModelFile>& recorded,
                         const std::string& source);

}  // namespace vggt_slam
