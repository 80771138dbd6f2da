// Error types shared by every module.
//
// Two tiers, as in docs/architecture.md:
//  * InputError: bad user input or configuration (a file, a frame, an option).
//    The message names the offending thing and says what would be valid. The
//    CLI prints it on one line and exits with code 1.
//  * InternalError: a broken invariant inside the library, thrown by
//    VGGT_SLAM_CHECK with the source file and line.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace vggt_slam {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message)
      : std::runtime_error(message) {}
};

class InternalError : public std::logic_error {
 public:
  explicit InternalError(const std::string& message)
      : std::logic_error(message) {}
};

namespace internal {
[[noreturn]] void ThrowCheckFailure(const char* file,
                                    int line,
                                    const char* condition,
                                    const std::string& message);
}  // namespace internal

}  // namespace vggt_slam

// Throws InputError with a message built by streaming `message_stream`, e.g.
//   VGGT_SLAM_THROW_INPUT(path << ":" << line << ": expected 8 columns");
#define VGGT_SLAM_THROW_INPUT(message_stream)         \
  do {                                                \
    std::ostringstream vggt_slam_stream_;             \
    vggt_slam_stream_ << message_stream;              \
    throw ::vggt_slam::InputError(vggt_slam_stream_.str()); \
  } while (false)

// Throws InternalError (with file and line) when `condition` is false.
#define VGGT_SLAM_CHECK(condition, message_stream)                        \
  do {                                                                    \
    if (!(condition)) {                                                   \
      std::ostringstream vggt_slam_stream_;                               \
      vggt_slam_stream_ << message_stream;                                \
      ::vggt_slam::internal::ThrowCheckFailure(                           \
          __FILE__, __LINE__, #condition, vggt_slam_stream_.str());       \
    }                                                                     \
  } while (false)
