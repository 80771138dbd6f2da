#include "vggt_slam/util/error.h"

namespace vggt_slam::internal {

void ThrowCheckFailure(const char* file,
                       int line,
                       const char* condition,
                       const std::string& message) {
  std::ostringstream out;
  out << "internal error at " << file << ":" << line << ": check '"
      << condition << "' failed";
  if (!message.empty()) out << ": " << message;
  throw InternalError(out.str());
}

}  // namespace vggt_slam::internal
