// File helpers. Every output of the tool is written through WriteFileAtomically
// so that a crash never leaves a half-written file that looks complete.
#pragma once

#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

namespace vggt_slam {

// Calls `write` with a stream to a temporary file next to `path`, then renames
// it over `path`. On any exception the temporary file is removed and the
// exception propagates; `path` is untouched. Throws InputError when the folder
// is not writable.
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write,
                         bool binary = false);

// Reads a whole text file into lines (without the trailing newline).
// Throws InputError naming the file when it cannot be opened.
std::vector<std::string> ReadLines(const std::filesystem::path& path);

// The whole file as one string; throws InputError naming it when unreadable.
std::string ReadTextFile(const std::filesystem::path& path);

// The file's size in bytes, 0 when it does not exist or cannot be read
// (sizes in reports, never a decision).
size_t FileSizeOrZero(const std::filesystem::path& path);

// Throws InputError naming the path when it is not an existing regular file.
void RequireFile(const std::filesystem::path& path, const std::string& what);

// Creates `path` (and parents) if needed; throws InputError if that fails or
// the folder is not writable.
void CreateWritableDirectory(const std::filesystem::path& path);

}  // namespace vggt_slam
