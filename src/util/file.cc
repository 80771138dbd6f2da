#include "vggt_slam/util/file.h"

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <sstream>
#include <system_error>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
namespace fs = std::filesystem;

namespace {
// Unique among the tasks of a cluster on one shared file system: process ids
// repeat across hosts, so the host name is part of it.
fs::path TemporarySibling(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  char host[256] = "host";
  ::gethostname(host, sizeof(host) - 1);
  fs::path temp = path;
  temp += ".tmp." + std::string(host) + "." + std::to_string(::getpid()) + "." +
          std::to_string(counter.fetch_add(1));
  return temp;
}
}  // namespace

void WriteFileAtomically(const fs::path& path,
                         const std::function<void(std::ostream&)>& write,
                         bool binary) {
  const fs::path temp = TemporarySibling(path);
  try {
    {
      std::ofstream out(
          temp, binary ? std::ios::binary | std::ios::trunc : std::ios::trunc);
      if (!out) {
        VGGT_SLAM_THROW_INPUT("cannot write " << path.string()
                                              << ": the folder does not exist "
                                                 "or is not writable");
      }
      write(out);
      out.flush();
      if (!out) {
        VGGT_SLAM_THROW_INPUT("writing " << path.string()
                                         << " failed (disk full?)");
      }
    }
    std::error_code error;
    fs::rename(temp, path, error);
    if (error) {
      VGGT_SLAM_THROW_INPUT("cannot move " << temp.string() << " to "
                                           << path.string() << ": "
                                           << error.message());
    }
  } catch (...) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    throw;
  }
}

std::vector<std::string> ReadLines(const fs::path& path) {
  RequireFile(path, "file");
  std::ifstream in(path);
  if (!in) VGGT_SLAM_THROW_INPUT("cannot open " << path.string());
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(std::move(line));
  }
  return lines;
}

std::string ReadTextFile(const fs::path& path) {
  RequireFile(path, "file");
  std::ifstream in(path, std::ios::binary);
  if (!in) VGGT_SLAM_THROW_INPUT("cannot open " << path.string());
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) VGGT_SLAM_THROW_INPUT("cannot read " << path.string());
  return text.str();
}

size_t FileSizeOrZero(const fs::path& path) {
  std::error_code error;
  const auto size = fs::file_size(path, error);
  return error ? 0 : static_cast<size_t>(size);
}

void RequireFile(const fs::path& path, const std::string& what) {
  std::error_code error;
  if (!fs::exists(path, error)) {
    VGGT_SLAM_THROW_INPUT(what << " " << path.string() << " does not exist");
  }
  if (!fs::is_regular_file(path, error)) {
    VGGT_SLAM_THROW_INPUT(what << " " << path.string()
                               << " is not a regular file");
  }
}

void CreateWritableDirectory(const fs::path& path) {
  std::error_code error;
  fs::create_directories(path, error);
  if (error || !fs::is_directory(path)) {
    VGGT_SLAM_THROW_INPUT("cannot create output folder "
                          << path.string() << ": " << error.message());
  }
  if (::access(path.c_str(), W_OK) != 0) {
    VGGT_SLAM_THROW_INPUT("output folder " << path.string()
                                           << " is not writable");
  }
}

}  // namespace vggt_slam
