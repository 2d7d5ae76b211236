#pragma once
// Outputs are written to a temporary file next to the target and renamed over
// it once complete, so that an interrupted run never leaves a half-written
// result behind. rename(2) within one directory is atomic on POSIX.
#include <functional>
#include <string>

namespace respira::data_io {

// Calls write(tmp_path) to produce the file, then renames tmp_path to path.
// If write throws, the temporary file is removed and the exception passes on.
// Throws IoError if the rename fails.
void WriteAtomically(const std::string& path,
                     const std::function<void(const std::string& tmp_path)>& write);

// Writes `content` (text or binary bytes) to path atomically.
void WriteFileAtomically(const std::string& path, const std::string& content);

// Reads a whole file; throws IoError naming the file if it cannot be opened or
// if it is larger than max_bytes (a guard against absurd inputs).
std::string ReadFileToString(const std::string& path,
                             std::size_t max_bytes = std::size_t(1) << 32);

// Creates a directory and its parents; throws IoError on failure.
void MakeDirectories(const std::string& dir);

}  // namespace respira::data_io
