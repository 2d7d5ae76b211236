#pragma once
// A run's output directory, replaced as a whole. A command that writes a run
// (simulate, import-mri, the coming fit) writes into a staging directory
// beside DIR (same parent, so a rename is atomic) and swaps it in at the end,
// completed or interrupted; the earlier run in DIR stays intact until then,
// and is gone afterwards, so old and new files are never mixed.
//
//   RunDirectory run(out, {force, "respira simulate scene.json --out run", version});
//   WriteEverything(run.staging());   // the paths under staging() become DIR's
//   run.Commit();                     // now DIR holds this run
//
// Which files are respira's: DIR/.respira_manifest.json lists every file
// respira wrote there (paths relative to DIR), the command and the version.
// Files respira did not write ("foreign": not in the manifest) are never
// deleted:
//   - a non-empty DIR without a manifest, or one holding foreign files, is
//     refused (IoError naming DIR and a few of the files) unless `force`;
//   - with `force`, foreign files and folders are kept: Commit moves them into
//     the new run at the same relative path (a folder the new run also has is
//     merged; a file whose very name the new run wrote becomes "NAME.kept")
//     and lists them in kept();
//   - the earlier run's files (those in its manifest) are deleted after the
//     swap, and so are the folders they leave empty.
//   - a folder of DIR that is itself a respira run (its own valid manifest, or
//     a staging marker), e.g. `simulate DIR/scene.json --out DIR/run` beside a
//     phantom in DIR, is respira's and not foreign (no refusal, no --force
//     needed), yet not this command's: Commit keeps it like a foreign entry
//     (listed in kept()), it is never deleted.
// Staging directories are named ".NAME.respira-staging-PID" and hold a marker
// file; one left by a crashed run (marker present, process gone) is removed
// when the next run into DIR starts. Nothing without the marker is removed.
// If the RunDirectory is destroyed without Commit (an exception), the staging
// directory is removed and DIR is untouched.
#include <string>
#include <vector>

namespace respira::data_io {

struct RunDirectoryOptions {
  // Write into a directory holding files respira did not write (kept, never deleted).
  bool force = false;
  std::string command;  // recorded in the manifest ("command")
  std::string version;  // recorded in the manifest ("respira_version")
};

class RunDirectory {
 public:
  static constexpr const char* kManifestName = ".respira_manifest.json";

  // Checks `directory` (Check), removes stale staging directories of crashed
  // runs into it, and creates the staging directory. Throws IoError.
  RunDirectory(const std::string& directory, const RunDirectoryOptions& options);
  ~RunDirectory();  // without Commit: removes the staging directory
  RunDirectory(const RunDirectory&) = delete;
  RunDirectory& operator=(const RunDirectory&) = delete;

  const std::string& directory() const { return directory_; }  // DIR, as given
  const std::string& staging() const { return staging_; }      // write here until Commit
  // Writes the manifest (every file now under staging()) and swaps the
  // staging directory in as DIR. Throws IoError (then DIR is as before).
  void Commit();
  bool committed() const { return committed_; }
  // Foreign entries and nested runs of DIR that Commit kept (relative paths, as now in DIR).
  const std::vector<std::string>& kept() const { return kept_; }

  // What a run into `directory` would meet, without touching anything:
  // throws IoError if it would be refused (see the header comment); returns
  // the foreign entries (relative paths) that `force` would keep (nested
  // respira runs, kept without `force`, are not listed).
  static std::vector<std::string> Check(const std::string& directory, bool force);

  // The files listed by DIR's manifest (relative paths, sorted); empty if
  // there is none. Throws IoError naming the manifest if it is malformed.
  static std::vector<std::string> ManifestFiles(const std::string& directory);

 private:
  std::string directory_;
  std::string staging_;
  RunDirectoryOptions options_;
  bool committed_ = false;
  std::vector<std::string> kept_;
};

}  // namespace respira::data_io
