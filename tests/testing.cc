#include "vggt_slam/testing/testing.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>

namespace vggt_slam::testing {
namespace fs = std::filesystem;

fs::path SharedDir() {
  if (const char* env = std::getenv("VGGT_SLAM_SHARED_DIR")) return env;
  return VGGT_SLAM_DEFAULT_SHARED_DIR;
}

fs::path SharedPath(const std::string& relative) {
  return SharedDir() / relative;
}

std::string TestDeviceName() {
  const char* env = std::getenv("VGGT_SLAM_TEST_DEVICE");
  return env != nullptr && std::string(env) == "cuda" ? "cuda" : "cpu";
}

fs::path SourceDir() { return VGGT_SLAM_SOURCE_DIR; }

fs::path BinaryDir() {
  if (const char* env = std::getenv("VGGT_SLAM_BINARY_DIR")) return env;
  return VGGT_SLAM_DEFAULT_BINARY_DIR;
}

fs::path CliPath() { return BinaryDir() / "tools" / "vggt-slam"; }

namespace {
// The folders MakeTempDir made in this process. A full ctest run leaves
// gigabytes of reconstructions behind, so they are removed once the test
// program's tests have all passed; after a failure they stay for inspection,
// and $VGGT_SLAM_KEEP_TEST_DIRS keeps them always.
class TempDirs : public ::testing::Environment {
 public:
  void Add(const fs::path& dir) {
    const std::lock_guard<std::mutex> lock(mutex_);
    dirs_.push_back(dir);
  }
  void TearDown() override {
    if (::testing::UnitTest::GetInstance()->Failed() ||
        std::getenv("VGGT_SLAM_KEEP_TEST_DIRS") != nullptr) {
      return;
    }
    const std::lock_guard<std::mutex> lock(mutex_);
    for (const fs::path& dir : dirs_) {
      std::error_code ignored;
      fs::remove_all(dir, ignored);
    }
    dirs_.clear();
  }

 private:
  std::mutex mutex_;
  std::vector<fs::path> dirs_;
};

// Registered before main (gtest owns it), so that its TearDown runs after the
// last test even when the first folder is made inside a test.
TempDirs* const temp_dirs =
    static_cast<TempDirs*>(::testing::AddGlobalTestEnvironment(new TempDirs));
}  // namespace

fs::path MakeTempDir(const std::string& label) {
  static std::atomic<int> counter{0};
  const fs::path dir =
      fs::temp_directory_path() /
      ("vggt_slam_test_" + label + "_" + std::to_string(::getpid()) + "_" +
       std::to_string(counter.fetch_add(1)));
  fs::remove_all(dir);
  fs::create_directories(dir);
  temp_dirs->Add(dir);
  return dir;
}

namespace {
std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}
}  // namespace

CommandResult RunCommand(const std::string& command) {
  const fs::path dir = MakeTempDir("cmd");
  const std::string full = command + " > " + (dir / "out").string() + " 2> " +
                           (dir / "err").string() + " < /dev/null";
  const int status = std::system(full.c_str());
  CommandResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = Slurp(dir / "out");
  result.err = Slurp(dir / "err");
  fs::remove_all(dir);
  return result;
}

pid_t Spawn(const std::vector<std::string>& arguments, const fs::path& output) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (std::freopen(output.c_str(), "w", stdout) == nullptr ||
        dup2(fileno(stdout), STDERR_FILENO) < 0) {
      _exit(126);
    }
    std::vector<char*> argv;
    for (const std::string& argument : arguments) {
      argv.push_back(const_cast<char*>(argument.c_str()));
    }
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

bool HaveFfmpeg() {
  static const bool have = RunCommand("ffmpeg -version").exit_code == 0;
  return have;
}

void MakeSevenScenesVideo(const fs::path& video,
                          int first,
                          int step,
                          int count,
                          double fps,
                          int width,
                          int height) {
  // ffmpeg reads an image sequence by a counter pattern: links 0000.jpg, ...
  const fs::path frames = MakeTempDir("video_frames");
  for (int i = 0; i < count; ++i) {
    char source[64];
    char link[32];
    std::snprintf(
        source, sizeof(source), "frame-%06d.color.jpg", first + i * step);
    std::snprintf(link, sizeof(link), "%04d.jpg", i);
    fs::create_symlink(SharedPath("data/sevenscenes_redkitchen") / source,
                       frames / link);
  }
  std::ostringstream command;
  command << "ffmpeg -nostdin -loglevel error -y -framerate " << fps << " -i '"
          << (frames / "%04d.jpg").string() << "'";
  if (width > 0) command << " -vf scale=" << width << ":" << height;
  command << " -c:v mjpeg -q:v 3 '" << video.string() << "'";
  const CommandResult result = RunCommand(command.str());
  fs::remove_all(frames);
  if (result.exit_code != 0) {
    throw std::runtime_error(command.str() + " failed: " + result.err);
  }
}

const fs::path& SmallSevenScenesVideo() {
  static const fs::path video = [] {
    const fs::path path = MakeTempDir("small_video") / "small.avi";
    MakeSevenScenesVideo(path, 0, 5, kSmallVideoFrames, kSmallVideoFps, 64, 48);
    return path;
  }();
  return video;
}

void WriteTruncatedCopy(const fs::path& from,
                        const fs::path& to,
                        double fraction) {
  const std::string bytes = Slurp(from);
  std::ofstream(to, std::ios::binary)
      << bytes.substr(0, static_cast<size_t>(bytes.size() * fraction));
}

}  // namespace vggt_slam::testing
