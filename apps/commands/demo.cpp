// respira demo --out DIR [--force] [--seed N]: the README's main job. Makes a
// synthetic subject from the generic trunk (pipeline/synthetic_subject.h),
// writes what a lab hands over into DIR/subject/, and prints each stage's time.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "commands/commands.h"
#include "exit_codes.h"
#include "respira/data_io/error.h"
#include "respira/pipeline/synthetic_subject.h"

namespace respira::apps {

namespace {

struct DemoArgs {
  std::string out;
  bool force = false;
  uint32_t seed = 1;
  bool quiet = false;
};

int RunDemo(const DemoArgs& a) {
  namespace fs = std::filesystem;
  const std::string subject_dir = a.out + "/subject";
  if (fs::exists(subject_dir) && !fs::is_empty(subject_dir) && !a.force)
    throw data_io::IoError(subject_dir, "--out", "holds an earlier demo subject; pass --force to replace it");
  if (a.force) fs::remove_all(subject_dir);
  pipeline::SyntheticSubjectOptions o;
  o.seed = a.seed;
  if (!a.quiet)
    o.progress = [](const std::string& m) {
      std::fprintf(stderr, "demo: %s\n", m.c_str());
      std::fflush(stderr);
    };
  const auto t0 = std::chrono::steady_clock::now();
  const pipeline::SyntheticSubjectSummary s = pipeline::WriteSyntheticSubject(o, subject_dir);
  std::printf("%s\n", s.BriefReport().c_str());
  for (const auto& [stage, t] : s.stage_wall_time_s) std::printf("  %-14s %7.2f s\n", stage.c_str(), t);
  std::printf("subject written in %.1f s: %s (fit configuration), %s (the truth)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              s.fit_config.c_str(), s.truth.c_str());
  return kExitSuccess;
}

}  // namespace

void AddDemoCommand(CLI::App& app, CommandRunner& run) {
  auto args = std::make_shared<DemoArgs>();
  auto* cmd = app.add_subcommand("demo", "The end-to-end demo: a synthetic subject, fitted as a user would");
  cmd->footer(
      "Writes DIR/subject/ (markers.c3d, labels.nii.gz, vp.csv, placement.json, fit.json, truth.json).");
  cmd->add_option("--out", args->out, "Output directory")->required();
  cmd->add_flag("--force", args->force, "Replace an earlier demo in DIR");
  cmd->add_option("--seed", args->seed, "Seed of the synthetic subject (warp, noise, gaps)");
  cmd->add_flag("--quiet", args->quiet, "No progress, only errors and the final summary");
  cmd->callback([args, &run] { run = [args] { return RunDemo(*args); }; });
}

}  // namespace respira::apps
