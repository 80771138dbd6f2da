// Small, strict string helpers for parsing text files and flags.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace vggt_slam {

// Splits on runs of spaces, tabs, commas or '\r'; empty fields are dropped.
std::vector<std::string_view> SplitFields(std::string_view line);

// Splits on `delimiter`, keeping empty fields.
std::vector<std::string> Split(std::string_view text, char delimiter);

std::string_view Trim(std::string_view text);
bool StartsWith(std::string_view text, std::string_view prefix);
bool EndsWith(std::string_view text, std::string_view suffix);
std::string ToLower(std::string_view text);

// Parses the whole of `text` as a finite or infinite double ("nan" and
// partial parses are rejected). Returns nullopt on failure.
std::optional<double> ParseDouble(std::string_view text);
std::optional<long long> ParseInt(std::string_view text);

// The last decimal number in a file name's stem, e.g. 1305031102.175304 for
// "1305031102.175304.png" or 12 for "frame_0012.jpg". nullopt if none.
std::optional<double> LastNumberInName(std::string_view file_name);

// `value` with `digits` decimals ("0.850") or in scientific notation with
// `digits` decimals of the mantissa ("1.25e-05"), for log lines.
std::string FormatFixed(double value, int digits);
std::string FormatScientific(double value, int digits);

}  // namespace vggt_slam
