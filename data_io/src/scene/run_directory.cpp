#include "respira/data_io/run_directory.h"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>  // renameat2 (glibc >= 2.28, _GNU_SOURCE)
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>

#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"

namespace respira::data_io {

namespace fs = std::filesystem;

namespace {

constexpr const char* kStagingMarker = ".respira_staging";

// DIR without trailing separators; its parent and name for the staging path.
fs::path Normalized(const std::string& directory) {
  fs::path p = fs::path(directory.empty() ? "." : directory).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // "out/" -> "out"
  return fs::absolute(p).lexically_normal();
}

std::string StagingPrefix(const fs::path& dir) { return "." + dir.filename().string() + ".respira-staging-"; }

// Regular files under root, relative, sorted (directories themselves are not listed).
std::vector<std::string> FilesUnder(const fs::path& root) {
  std::vector<std::string> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(root, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (!it->is_directory()) files.push_back(it->path().lexically_relative(root).generic_string());
  std::sort(files.begin(), files.end());
  return files;
}

// Entries of `dir` that are not respira's: not in `files` and not a folder on
// the way to one of them. A foreign folder is one entry (kept as a whole).
void CollectForeign(const fs::path& root, const fs::path& dir, const std::set<std::string>& files,
                    const std::set<std::string>& folders, std::vector<std::string>* foreign) {
  std::error_code ec;
  std::vector<fs::path> entries;
  for (const auto& e : fs::directory_iterator(dir, ec)) entries.push_back(e.path());
  std::sort(entries.begin(), entries.end());
  for (const fs::path& p : entries) {
    const std::string rel = p.lexically_relative(root).generic_string();
    if (rel == RunDirectory::kManifestName || files.count(rel)) continue;
    if (folders.count(rel) && fs::is_directory(fs::symlink_status(p, ec)))
      CollectForeign(root, p, files, folders, foreign);
    else
      foreign->push_back(rel);
  }
}

std::vector<std::string> Foreign(const fs::path& dir, const std::vector<std::string>& manifest_files) {
  const std::set<std::string> files(manifest_files.begin(), manifest_files.end());
  std::set<std::string> folders;
  for (const std::string& f : manifest_files)
    for (fs::path p = fs::path(f).parent_path(); !p.empty(); p = p.parent_path())
      folders.insert(p.generic_string());
  std::vector<std::string> foreign;
  CollectForeign(dir, dir, files, folders, &foreign);
  return foreign;
}

// A folder of DIR that is itself a respira run, known by its own valid
// manifest (`respira simulate DIR/scene.json --out DIR/run` into a phantom's
// DIR), or the staging directory of one. It is respira's, so it does not make
// DIR "foreign"; but this command did not write it, so it is kept, not deleted.
bool IsNestedRun(const fs::path& p) {
  std::error_code ec;
  if (!fs::is_directory(fs::symlink_status(p, ec))) return false;
  if (fs::is_regular_file(p / kStagingMarker, ec)) return true;
  if (!fs::is_regular_file(p / RunDirectory::kManifestName, ec)) return false;
  try {
    RunDirectory::ManifestFiles(p.string());
    return true;
  } catch (const IoError&) {
    return false;  // a malformed manifest proves nothing: foreign
  }
}

// Splits the foreign entries of `dir` into nested respira runs and the rest.
std::vector<std::string> WithoutNestedRuns(const fs::path& dir, const std::vector<std::string>& foreign) {
  std::vector<std::string> rest;
  for (const std::string& f : foreign)
    if (!IsNestedRun(dir / f)) rest.push_back(f);
  return rest;
}

std::string FirstFew(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size() && i < 3; ++i) s += (i ? ", '" : "'") + names[i] + "'";
  if (names.size() > 3) s += ", ...";
  return s;
}

bool ProcessAlive(long pid) {
  if (pid <= 0) return false;
  if (pid == static_cast<long>(::getpid())) return false;  // a crashed earlier holder of our pid
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

// Removes the staging directories of crashed runs into dir: those with the
// marker whose process is gone.
void RemoveStaleStaging(const fs::path& dir) {
  std::error_code ec;
  const std::string prefix = StagingPrefix(dir);
  for (const auto& e : fs::directory_iterator(dir.parent_path(), ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const fs::path marker = e.path() / kStagingMarker;
    if (!fs::is_regular_file(marker, ec)) continue;  // not (or no longer) a staging directory of ours
    long pid = -1;
    std::ifstream(marker) >> pid;
    if (!ProcessAlive(pid)) fs::remove_all(e.path(), ec);
  }
}

// After the swap: removes the earlier run's files (its manifest's) and the
// folders left empty. Returns false if something else remained.
bool RemoveEarlierRun(const fs::path& old_root, const std::vector<std::string>& files) {
  std::error_code ec;
  for (const std::string& f : files) fs::remove(old_root / f, ec);
  fs::remove(old_root / RunDirectory::kManifestName, ec);
  // Folders, deepest first.
  std::vector<fs::path> folders;
  for (auto it = fs::recursive_directory_iterator(old_root, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
    if (it->is_directory() && !it->is_symlink()) folders.push_back(it->path());
  std::sort(folders.begin(), folders.end(),
            [](const fs::path& a, const fs::path& b) { return a.native().size() > b.native().size(); });
  for (const fs::path& f : folders)
    if (fs::is_empty(f, ec)) fs::remove(f, ec);
  fs::remove(old_root, ec);  // only if empty
  return !fs::exists(old_root, ec);
}

}  // namespace

std::vector<std::string> RunDirectory::ManifestFiles(const std::string& directory) {
  const fs::path manifest = Normalized(directory) / kManifestName;
  std::error_code ec;
  if (!fs::exists(manifest, ec)) return {};
  const std::string path = (fs::path(directory) / kManifestName).string();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadFileToString(manifest.string(), std::size_t(1) << 28));
  } catch (const nlohmann::json::exception& e) {
    throw IoError(path, "", std::string("not a respira manifest (invalid JSON): ") + e.what());
  }
  if (!j.is_object() || j.value("format", "") != "respira-run-manifest")
    throw IoError(path, "/format", "expected \"respira-run-manifest\"");
  if (!j.contains("files") || !j["files"].is_array())
    throw IoError(path, "/files", "expected an array of file names");
  std::vector<std::string> files;
  for (size_t i = 0; i < j["files"].size(); ++i) {
    const auto& f = j["files"][i];
    const std::string name = f.is_string() ? f.get<std::string>() : "";
    // Relative paths inside DIR only: a manifest must not make us delete elsewhere.
    const fs::path p(name);
    if (name.empty() || p.is_absolute() || p.lexically_normal().generic_string().rfind("..", 0) == 0)
      throw IoError(path, "/files/" + std::to_string(i), "expected a relative path inside the directory");
    files.push_back(p.lexically_normal().generic_string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::string> RunDirectory::Check(const std::string& directory, bool force) {
  const fs::path dir = Normalized(directory);
  std::error_code ec;
  if (!fs::exists(dir, ec)) return {};
  if (!fs::is_directory(dir, ec)) throw IoError(directory, "", "exists and is not a directory");
  if (fs::is_empty(dir, ec)) return {};
  const bool has_manifest = fs::exists(dir / kManifestName, ec);
  std::vector<std::string> files;
  if (has_manifest) {
    try {
      files = ManifestFiles(directory);
    } catch (const IoError&) {
      if (!force) throw;
      // Forced: the manifest is not trusted, so everything is foreign (kept).
    }
  }
  const std::vector<std::string> foreign = WithoutNestedRuns(dir, Foreign(dir, files));
  if (!force && !foreign.empty()) {
    const std::string advice =
        ": refusing to write a run into it (choose a new or empty directory, or pass --force to write the "
        "run "
        "there: files respira did not write are kept, never deleted)";
    if (!has_manifest)
      throw IoError(directory, "",
                    "is not empty and holds no respira run (no " + std::string(kManifestName) +
                        "; it holds " + FirstFew(foreign) + ")" + advice);
    throw IoError(directory, "",
                  "holds " + std::to_string(foreign.size()) + " file(s) that respira did not write (" +
                      FirstFew(foreign) + ")" + advice);
  }
  return foreign;
}

RunDirectory::RunDirectory(const std::string& directory, const RunDirectoryOptions& options)
    : directory_(directory.empty() ? std::string(".") : directory), options_(options) {
  const fs::path dir = Normalized(directory_);
  if (dir.filename().empty() || dir == dir.root_path() || dir == fs::current_path())
    throw IoError(directory_, "", "cannot hold a run (use a sub-directory)");
  Check(directory_, options_.force);
  MakeDirectories(dir.parent_path().string());
  RemoveStaleStaging(dir);
  const fs::path staging = dir.parent_path() / (StagingPrefix(dir) + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(staging, ec);  // ours by name and pid: left by a crashed process of the same pid
  MakeDirectories(staging.string());
  staging_ = staging.string();
  WriteFileAtomically((staging / kStagingMarker).string(), std::to_string(::getpid()) + "\n");
}

RunDirectory::~RunDirectory() {
  if (committed_ || staging_.empty()) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);  // only this run's files: foreign ones are moved in by Commit alone
}

void RunDirectory::Commit() {
  if (committed_) return;
  const fs::path dir = Normalized(directory_), staging(staging_);
  std::error_code ec;
  fs::remove(staging / kStagingMarker, ec);
  // 1. The manifest of this run: everything now in staging.
  nlohmann::json manifest;
  manifest["format"] = "respira-run-manifest";
  manifest["version"] = 1;
  manifest["command"] = options_.command;
  manifest["respira_version"] = options_.version;
  manifest["note"] =
      "files respira wrote in this directory; a later run into it replaces them, and keeps (never deletes) "
      "any file not listed here";
  manifest["files"] = FilesUnder(staging);
  WriteFileAtomically((staging / kManifestName).string(), manifest.dump(2) + "\n");

  if (!fs::exists(dir, ec)) {
    if (std::rename(staging_.c_str(), dir.c_str()) != 0)
      throw IoError(directory_, "", std::string("cannot move the run into place: ") + std::strerror(errno));
    committed_ = true;
    return;
  }
  // 2. Foreign entries (only with force: Check refused them otherwise) and
  //    nested respira runs move into the new run, so that the swap keeps them.
  std::vector<std::string> old_files;
  try {
    old_files = ManifestFiles(directory_);
  } catch (const IoError&) {
    if (!options_.force) throw;
  }
  const std::vector<std::string> foreign = Foreign(dir, old_files);
  if (!options_.force && !WithoutNestedRuns(dir, foreign).empty())
    throw IoError(directory_, "",
                  "files respira did not write appeared during the run (" + FirstFew(foreign) +
                      "); the run is left in " + staging_);
  std::vector<std::pair<fs::path, fs::path>> moved;  // from DIR, to staging
  auto move_back = [&] {
    for (const auto& [from, to] : moved) fs::rename(to, from, ec);
  };
  // Moves DIR/rel to staging/rel; a folder whose name the new run also has is
  // merged entry by entry; a file whose name it has becomes "NAME.kept".
  std::function<void(const fs::path&)> keep = [&](const fs::path& rel) {
    const fs::path from = dir / rel;
    fs::path to = staging / rel;
    if (fs::is_directory(fs::symlink_status(from, ec)) && fs::is_directory(fs::symlink_status(to, ec))) {
      std::vector<fs::path> entries;
      for (const auto& e : fs::directory_iterator(from, ec)) entries.push_back(e.path().filename());
      std::sort(entries.begin(), entries.end());
      for (const fs::path& e : entries) keep(rel / e);
      return;
    }
    for (int n = 0; fs::exists(fs::symlink_status(to, ec)); ++n)
      to = staging / (rel.string() + ".kept" + (n ? std::to_string(n) : ""));
    fs::create_directories(to.parent_path(), ec);
    fs::rename(from, to, ec);
    if (ec) {
      const std::string why = ec.message();
      move_back();
      throw IoError(directory_, "", "cannot keep '" + rel.generic_string() + "' in the new run: " + why);
    }
    moved.emplace_back(from, to);
    kept_.push_back(to.lexically_relative(staging).generic_string());
  };
  for (const std::string& f : foreign) keep(fs::path(f));
  // 3. The swap: atomic where the file system has RENAME_EXCHANGE, else two renames.
  fs::path old_root = staging;
  if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, dir.c_str(), RENAME_EXCHANGE) != 0) {
    old_root =
        dir.parent_path() / ("." + dir.filename().string() + ".respira-old-" + std::to_string(::getpid()));
    fs::remove_all(old_root, ec);
    if (std::rename(dir.c_str(), old_root.c_str()) != 0 || std::rename(staging_.c_str(), dir.c_str()) != 0) {
      const std::string why = std::strerror(errno);
      if (!fs::exists(dir, ec)) std::rename(old_root.c_str(), dir.c_str());
      move_back();
      throw IoError(directory_, "", "cannot move the run into place: " + why);
    }
  }
  committed_ = true;
  // 4. The earlier run's files go; anything else there (a file created during
  //    the swap) is left where it is.
  RemoveEarlierRun(old_root, old_files);
}

}  // namespace respira::data_io
