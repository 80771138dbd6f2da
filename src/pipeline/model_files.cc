#include "vggt_slam/pipeline/model_files.h"

#include <openssl/evp.h>

#include <array>
#include <fstream>
#include <memory>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {

std::string Sha256OfFile(const std::filesystem::path& path) {
  RequireFile(path, "model file");
  std::ifstream in(path, std::ios::binary);
  if (!in) VGGT_SLAM_THROW_INPUT("cannot open " << path.string());
  const std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> context(
      EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  VGGT_SLAM_CHECK(context != nullptr &&
                      EVP_DigestInit_ex(context.get(), EVP_sha256(), nullptr),
                  "OpenSSL cannot start a SHA-256 digest");
  std::vector<char> buffer(1 << 20);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    if (in.gcount() > 0) {
      VGGT_SLAM_CHECK(
          EVP_DigestUpdate(context.get(), buffer.data(), in.gcount()),
          "OpenSSL SHA-256 update failed");
    }
  }
  if (in.bad()) VGGT_SLAM_THROW_INPUT("cannot read " << path.string());
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  VGGT_SLAM_CHECK(EVP_DigestFinal_ex(context.get(), digest.data(), &length),
                  "OpenSSL SHA-256 final failed");
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 15];
  }
  return hex;
}

ModelFile DescribeModelFile(const std::string& role,
                            const std::filesystem::path& path) {
  ModelFile file;
  file.role = role;
  file.path = path;
  file.sha256 = Sha256OfFile(path);
  file.bytes = FileSizeOrZero(path);
  return file;
}

void CheckSameModelFiles(const std::vector<ModelFile>& used,
                         const std::vector<ModelFile>& recorded,
                         const std::string& source) {
  for (const ModelFile& before : recorded) {
    const ModelFile* now = nullptr;
    for (const ModelFile& file : used) {
      if (file.role == before.role) now = &file;
    }
    if (now == nullptr) {
      VGGT_SLAM_THROW_INPUT(source << " was made with a " << before.role
                                   << " file (" << before.path.string()
                                   << ") that this run does not use");
    }
    if (now->sha256 != before.sha256) {
      VGGT_SLAM_THROW_INPUT(
          source << ": the " << before.role << " file " << now->path.string()
                 << " has SHA-256 " << now->sha256 << ", the recorded run used "
                 << before.path.string() << " with " << before.sha256
                 << "; give the same file to rerun it");
    }
  }
}

}  // namespace vggt_slam
