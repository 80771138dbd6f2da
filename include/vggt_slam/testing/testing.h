// Test support shared by every test executable (library vggt_slam::testing).
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

#include "vggt_slam/util/error.h"

namespace vggt_slam::testing {

// The shared data folder: $VGGT_SLAM_SHARED_DIR, else ../shared beside the
// project root (as configured by CMake).
std::filesystem::path SharedDir();

// A path inside SharedDir(), e.g. SharedPath("data/tum_fr1").
std::filesystem::path SharedPath(const std::string& relative);

// The device the network tests run on: "cuda" when $VGGT_SLAM_TEST_DEVICE is
// "cuda" (scripts/gpu_check.sh), else "cpu".
std::string TestDeviceName();

// The project's source and build folders.
std::filesystem::path SourceDir();
std::filesystem::path BinaryDir();

// The built vggt-slam executable.
std::filesystem::path CliPath();

// A fresh, empty folder under the system temp dir, unique per call. Removed
// after the test program's last test when all its tests passed (kept after a
// failure, or always with $VGGT_SLAM_KEEP_TEST_DIRS set).
std::filesystem::path MakeTempDir(const std::string& label);

// Runs a shell command; returns its exit code and captures stdout and stderr.
struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};
CommandResult RunCommand(const std::string& command);

// Starts arguments[0] (a path) with the rest as its arguments, stdout and
// stderr into `output`, without waiting; returns its pid (-1 when fork
// fails).
pid_t Spawn(const std::vector<std::string>& arguments,
            const std::filesystem::path& output = "/dev/null");

// Whether the ffmpeg command-line tool runs (the video tests make their
// videos with it at test time; none is committed).
bool HaveFfmpeg();

// Encodes `count` 7-Scenes colour frames (SharedPath's redkitchen frames
// first, first + step, ...) into `video` with ffmpeg at `fps`, scaled to
// width x height (0: as they are), as MJPEG: every frame is coded on its
// own, so a copy cut short keeps a decodable prefix. The extension of
// `video` picks the container (.avi). Throws std::runtime_error when
// ffmpeg fails.
void MakeSevenScenesVideo(const std::filesystem::path& video,
                          int first,
                          int step,
                          int count,
                          double fps,
                          int width = 0,
                          int height = 0);

// A 64x48 px MJPEG .avi of kSmallVideoFrames 7-Scenes frames (0, 5, ...,
// 95) at kSmallVideoFps, made by MakeSevenScenesVideo once per process.
constexpr int kSmallVideoFrames = 20;
constexpr double kSmallVideoFps = 15.0;
const std::filesystem::path& SmallSevenScenesVideo();

// Writes the first `fraction` (0 to 1) of the bytes of `from` to `to`.
void WriteTruncatedCopy(const std::filesystem::path& from,
                        const std::filesystem::path& to,
                        double fraction);

// What the InputError thrown by `call` says; "" when it throws none.
template <class Call>
std::string InputErrorOf(Call call) {
  try {
    call();
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

inline bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace vggt_slam::testing
