// The one way to write an options struct's `bool Check(std::string* why)
// const` (docs/architecture.md, "Options and errors"): every failed rule
// names the option, says what is allowed and prints the bad value, e.g.
//   max_corners must be >= 1 (got 0)
//   alignment.ransac_confidence must be in (0, 1) (got 1.5)
//
//   bool KeyframeSelectorOptions::Check(std::string* why) const {
//     VGGT_SLAM_CHECK_OPTION(max_corners >= 1, max_corners, ">= 1");
//     VGGT_SLAM_CHECK_NESTED_OPTIONS(solver);
//     return true;
//   }
//
// Both macros return false from the enclosing Check() (and fill *why unless
// it is null) when the rule fails; they expect the parameter to be `why`.
#pragma once

#include <ostream>
#include <sstream>
#include <string>
#include <type_traits>

namespace vggt_slam::internal {

template <typename T>
void StreamOptionValue(std::ostream& out, const T& value) {
  if constexpr (std::is_same_v<T, bool>) {
    out << (value ? "true" : "false");
  } else if constexpr (std::is_enum_v<T>) {
    out << static_cast<long long>(value);
  } else {
    out << value;
  }
}

// Sets *why to "<name> must be <allowed> (got <value>)"; returns false.
template <typename T>
bool FailOption(std::string* why,
                const char* name,
                const T& value,
                const char* allowed) {
  if (why != nullptr) {
    std::ostringstream message;
    message << name << " must be " << allowed << " (got ";
    StreamOptionValue(message, value);
    message << ")";
    *why = message.str();
  }
  return false;
}

// Sets *why to "<name>.<inner>"; returns false.
inline bool FailNestedOption(std::string* why,
                             const char* name,
                             const std::string& inner) {
  if (why != nullptr) *why = std::string(name) + "." + inner;
  return false;
}

}  // namespace vggt_slam::internal

// Returns false from Check() with "<option> must be <allowed> (got <value>)"
// when `condition` is false. `option` is the field (or expression) whose
// value is printed; its spelling is the name in the message.
#define VGGT_SLAM_CHECK_OPTION(condition, option, allowed) \
  do {                                                     \
    if (!(condition)) {                                    \
      return ::vggt_slam::internal::FailOption(            \
          why, #option, (option), allowed);                \
    }                                                      \
  } while (false)

// The same with the name given as a string, for an option whose field name
// is not what the user types (an optional's value, a CLI flag).
// `value` is evaluated only when the rule fails.
#define VGGT_SLAM_CHECK_OPTION_NAMED(condition, name, value, allowed)      \
  do {                                                                     \
    if (!(condition)) {                                                    \
      return ::vggt_slam::internal::FailOption(why, name, value, allowed); \
    }                                                                      \
  } while (false)

// Returns false from Check() with "<member>.<reason>" when the nested options
// struct `member` fails its own Check().
#define VGGT_SLAM_CHECK_NESTED_OPTIONS(member)        \
  do {                                                \
    std::string vggt_slam_inner_why_;                 \
    if (!(member).Check(&vggt_slam_inner_why_)) {     \
      return ::vggt_slam::internal::FailNestedOption( \
          why, #member, vggt_slam_inner_why_);        \
    }                                                 \
  } while (false)
