#include "vggt_slam/util/string.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <sstream>

namespace vggt_slam {
namespace {

std::string Format(double value, int digits, std::ios_base::fmtflags notation) {
  std::ostringstream text;
  text.setf(notation, std::ios_base::floatfield);
  text.precision(digits);
  text << value;
  return text.str();
}

}  // namespace

std::string FormatFixed(double value, int digits) {
  return Format(value, digits, std::ios_base::fixed);
}

std::string FormatScientific(double value, int digits) {
  return Format(value, digits, std::ios_base::scientific);
}
namespace {
bool IsFieldSeparator(char c) {
  return c == ' ' || c == '\t' || c == ',' || c == '\r' || c == '\n';
}
bool IsDigit(char c) { return c >= '0' && c <= '9'; }
}  // namespace

std::vector<std::string_view> SplitFields(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsFieldSeparator(line[i])) ++i;
    const size_t begin = i;
    while (i < line.size() && !IsFieldSeparator(line[i])) ++i;
    if (i > begin) fields.push_back(line.substr(begin, i - begin));
  }
  return fields;
}

std::vector<std::string> Split(std::string_view text, char delimiter) {
  std::vector<std::string> parts;
  size_t begin = 0;
  while (true) {
    const size_t end = text.find(delimiter, begin);
    parts.emplace_back(text.substr(begin, end - begin));
    if (end == std::string_view::npos) break;
    begin = end + 1;
  }
  return parts;
}

std::string_view Trim(std::string_view text) {
  size_t begin = 0;
  size_t end = text.size();
  while (begin < end && std::isspace(static_cast<unsigned char>(text[begin])))
    ++begin;
  while (end > begin && std::isspace(static_cast<unsigned char>(text[end - 1])))
    --end;
  return text.substr(begin, end - begin);
}

bool StartsWith(std::string_view text, std::string_view prefix) {
  return text.substr(0, prefix.size()) == prefix;
}

bool EndsWith(std::string_view text, std::string_view suffix) {
  return text.size() >= suffix.size() &&
         text.substr(text.size() - suffix.size()) == suffix;
}

std::string ToLower(std::string_view text) {
  std::string lower(text);
  std::transform(
      lower.begin(), lower.end(), lower.begin(), [](unsigned char c) {
        return static_cast<char>(std::tolower(c));
      });
  return lower;
}

std::optional<double> ParseDouble(std::string_view text) {
  if (text.empty()) return std::nullopt;
  // from_chars does not accept a leading '+', which some writers emit.
  if (text.front() == '+') text.remove_prefix(1);
  double value = 0.0;
  const auto [end, error] =
      std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() ||
      std::isnan(value)) {
    return std::nullopt;
  }
  return value;
}

std::optional<long long> ParseInt(std::string_view text) {
  if (text.empty()) return std::nullopt;
  if (text.front() == '+') text.remove_prefix(1);
  long long value = 0;
  const auto [end, error] =
      std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size()) {
    return std::nullopt;
  }
  return value;
}

std::optional<double> LastNumberInName(std::string_view file_name) {
  const size_t slash = file_name.find_last_of('/');
  if (slash != std::string_view::npos) file_name.remove_prefix(slash + 1);
  // Drop the extension so that "12.png" does not read as "12." plus garbage.
  const size_t dot = file_name.find_last_of('.');
  if (dot != std::string_view::npos && dot > 0) {
    const std::string_view extension = file_name.substr(dot + 1);
    const bool extension_is_number =
        !extension.empty() &&
        std::all_of(extension.begin(), extension.end(), IsDigit);
    if (!extension_is_number) file_name = file_name.substr(0, dot);
  }
  // Scan backwards for the last run of digits, optionally with one '.'.
  size_t end = file_name.size();
  while (end > 0 && !IsDigit(file_name[end - 1])) --end;
  if (end == 0) return std::nullopt;
  size_t begin = end;
  bool seen_dot = false;
  while (begin > 0) {
    const char c = file_name[begin - 1];
    if (IsDigit(c)) {
      --begin;
    } else if (c == '.' && !seen_dot && begin >= 2 &&
               IsDigit(file_name[begin - 2])) {
      seen_dot = true;
      --begin;
    } else {
      break;
    }
  }
  return ParseDouble(file_name.substr(begin, end - begin));
}

}  // namespace vggt_slam
