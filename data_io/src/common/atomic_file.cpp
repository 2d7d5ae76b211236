#include "respira/data_io/atomic_file.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "respira/data_io/error.h"

namespace respira::data_io {

void WriteAtomically(const std::string& path,
                     const std::function<void(const std::string& tmp_path)>& write) {
  // The pid keeps two concurrent writers of the same target apart.
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  try {
    write(tmp);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw IoError(path, "", "cannot rename temporary file into place: " + why);
  }
}

void WriteFileAtomically(const std::string& path, const std::string& content) {
  WriteAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(path, "", std::string("cannot open for writing: ") + std::strerror(errno));
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.close();
    if (!out) throw IoError(path, "", "write failed (disk full?)");
  });
}

std::string ReadFileToString(const std::string& path, std::size_t max_bytes) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw IoError(path, "", "no such file");
  if (std::filesystem::is_directory(path, ec)) throw IoError(path, "", "is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, "", std::string("cannot open: ") + std::strerror(errno));
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw IoError(path, "", "cannot determine file size");
  if (static_cast<std::size_t>(size) > max_bytes)
    throw IoError(path, "", "file of " + std::to_string(size) + " bytes exceeds the limit of " +
                                std::to_string(max_bytes) + " bytes");
  in.seekg(0);
  std::string s(static_cast<std::size_t>(size), '\0');
  in.read(s.data(), size);
  if (!in) throw IoError(path, "", "read failed");
  return s;
}

void MakeDirectories(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir, "", "cannot create directory: " + ec.message());
}

}  // namespace respira::data_io
