// respira demo --out DIR [--force] [--seed N]: the README's main job. Makes a
// synthetic subject from the generic trunk (pipeline/synthetic_subject.h),
// writes what a lab hands over into DIR/subject/, runs the fit on those files
// exactly as `respira fit DIR/subject/fit.json --out DIR/fit` would
// (pipeline::RunFit; a rerun resumes), prints each stage's time, where the
// report is, and the recovered parameters against the truth, also written to
// DIR/recovery.csv.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "commands/commands.h"
#include "exit_codes.h"
#include "interrupt.h"
#include "respira/data_io/atomic_file.h"
#include "respira/data_io/error.h"
#include "respira/pipeline/fit.h"
#include "respira/pipeline/fit_config.h"
#include "respira/pipeline/synthetic_subject.h"
#include "respira/report/report.h"
#include "log.h"
#include "version.h"

namespace respira::apps {

namespace {

struct DemoArgs {
  std::string out;
  bool force = false;
  uint32_t seed = 1;
  double subject_mesh_mm = 0;  // 0: the synthetic subject's default
};

int RunDemo(const DemoArgs& a) {
  namespace fs = std::filesystem;
  const std::string subject_dir = a.out + "/subject";
  if (fs::exists(subject_dir) && !fs::is_empty(subject_dir) && !a.force)
    throw data_io::IoError(subject_dir, "--out", "holds an earlier demo subject; pass --force to replace it");
  if (a.force) fs::remove_all(subject_dir);
  pipeline::SyntheticSubjectOptions o;
  o.seed = a.seed;
  if (a.subject_mesh_mm > 0) o.subject_mesh_size_mm = a.subject_mesh_mm;
  o.progress = [](const std::string& m) { Info("demo: %s\n", m.c_str()); };
  const auto t0 = std::chrono::steady_clock::now();
  const pipeline::SyntheticSubjectSummary s = pipeline::WriteSyntheticSubject(o, subject_dir);
  Summary("%s\n", s.BriefReport().c_str());
  for (const auto& [stage, t] : s.stage_wall_time_s)
    Summary("  subject %-14s %7.2f s\n", stage.c_str(), t);
  const double subject_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // The fit, on the written configuration, as `respira fit` runs it.
  const pipeline::FitConfig config = pipeline::LoadFitConfig(s.fit_config);
  InterruptGuard interrupt;
  pipeline::FitOptions f;
  f.out_dir = a.out + "/fit";
  f.force = a.force;
  f.stop_requested = [&interrupt] { return interrupt.Requested(); };
  f.program_version = kVersion;
  f.git_commit = kGitCommit;
  f.command_line = "respira fit '" + s.fit_config + "' --out '" + f.out_dir + "'";
  const pipeline::FitSummary fit = pipeline::RunFit(config, f, [](const pipeline::ProgressEvent& e) {
    if (e.event == "warning")
      Warning("%s: %s", e.stage.c_str(), e.message.c_str());
    else if (e.event == "stage")
      Info("demo: fit: %s: %s\n", e.stage.c_str(), e.message.c_str());
  });
  Summary("%s", fit.FullReport().c_str());
  if (fit.status == "incomplete") {
    std::fprintf(stderr, "respira: demo interrupted; rerun the same command to resume the fit\n");
    return interrupt.Requested() ? interrupt.ExitCode() : kExitInternalError;
  }
  if (fit.status == "failed") {
    std::fprintf(stderr, "respira: error: the demo's fit failed: %s\n", fit.message.c_str());
    return kExitSimulationFailed;
  }

  // The truth into the run's fit.json, and the report rebuilt with it, so
  // that the report puts each estimate beside its truth (a user's fit has
  // none; the report reads only the run directory).
  {
    const std::string fit_json = f.out_dir + "/fit.json";
    nlohmann::json run = nlohmann::json::parse(data_io::ReadFileToString(fit_json));
    run["truth"] = nlohmann::json::parse(data_io::ReadFileToString(s.truth));
    data_io::WriteFileAtomically(fit_json, run.dump(2) + "\n");
    const report::ReportSummary r = report::BuildReport(f.out_dir, report::ReportOptions{});
    for (const std::string& w : r.warnings) Info("demo: report: %s\n", w.c_str());
  }

  // Recovered against the truth.
  const nlohmann::json calibration =
      nlohmann::json::parse(data_io::ReadFileToString(f.out_dir + "/calibrate/calibration.json"));
  std::ostringstream csv;
  csv.precision(10);
  csv << "parameter,truth,start,value,standard_error,ci95_lo,ci95_hi,relative_error,identifiable\n";
  Summary("\n%-18s %12s %12s %12s %12s %9s\n", "parameter", "truth", "start", "recovered", "std.error",
              "error");
  double worst = 0;
  for (const pipeline::TruthParameter& p : s.parameters) {
    const nlohmann::json* r = nullptr;
    for (const auto& q : calibration.at("parameters"))
      if (q.at("name") == p.name) r = &q;
    if (r == nullptr)
      throw data_io::IoError(f.out_dir + "/calibrate/calibration.json", "/parameters",
                             "no parameter \"" + p.name + "\"");
    const double value = r->at("value").get<double>();
    const double se = r->at("standard_error").is_number() ? r->at("standard_error").get<double>() : NAN;
    const auto& ci = r->at("ci95");
    const double lo = ci.is_array() ? ci[0].get<double>() : NAN,
                 hi = ci.is_array() ? ci[1].get<double>() : NAN;
    const double err = value / p.truth - 1;
    worst = std::max(worst, std::abs(err));
    Summary("%-18s %12.6g %12.6g %12.6g %12.4g %+8.1f%%\n", p.name.c_str(), p.truth, p.start, value, se,
                100 * err);
    csv << p.name << "," << p.truth << "," << p.start << "," << value << "," << se << "," << lo << "," << hi
        << "," << err << "," << (r->at("identifiable").get<bool>() ? "true" : "false") << "\n";
  }
  data_io::WriteFileAtomically(a.out + "/recovery.csv", csv.str());
  double fit_s = 0;
  for (const pipeline::StageResult& st : fit.stages) fit_s += st.wall_time_s;
  Summary("\nworst parameter error %.1f%%; subject %.1f s, fit %.1f s (stages above), total %.1f s\n",
              100 * worst, subject_s, fit_s,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  Summary("report: %s/report/report.html\nrecovery table: %s/recovery.csv\ntruth: %s\n",
              f.out_dir.c_str(), a.out.c_str(), s.truth.c_str());
  // A poor stage the configuration accepts (the registration's iteration cap)
  // is a note here: the demo's verdict is the table above.
  if (fit.poor())
    Summary(
        "note: a stage completed with a poor or non-converged fit that fit.json accepts (see %s/fit.json)\n",
        f.out_dir.c_str());
  return kExitSuccess;
}

}  // namespace

void AddDemoCommand(CLI::App& app, CommandRunner& run) {
  auto args = std::make_shared<DemoArgs>();
  auto* cmd = app.add_subcommand("demo", "The end-to-end demo: a synthetic subject, fitted as a user would");
  cmd->footer(
      "Writes DIR/subject/ (markers.c3d, labels.nii.gz, vp.csv, placement.json, fit.json, truth.json),\n"
      "DIR/fit/ (the `respira fit` run directory, report in DIR/fit/report/) and DIR/recovery.csv.\n"
      "Exit codes: 0 completed; 2 bad input; 3 a stage failed; 4 a poor or non-converged fit.");
  cmd->add_option("--out", args->out, "Output directory")->required();
  cmd->add_flag("--force", args->force, "Replace an earlier demo in DIR");
  cmd->add_option("--seed", args->seed, "Seed of the synthetic subject (warp, noise, gaps)");
  cmd->add_option("--subject-mesh-mm", args->subject_mesh_mm,
                  "Mean edge of the synthetic subject's mesh, mm (default 18; the fit uses 20)");
  cmd->callback([args, &run] { run = [args] { return RunDemo(*args); }; });
}

}  // namespace respira::apps
