#pragma once
// The quantitative error report of a fit run directory (issue 11, section 2).
//
//   respira::report::ReportOptions options;
//   respira::report::ReportSummary s = respira::report::BuildReport("out/fit", options);
//   std::cout << s.BriefReport() << "\n";   // s.html_path = out/fit/report/report.html
//
// BuildReport reads only the files of the run directory (the layout of
// `respira fit CONFIG --out DIR`: provenance.json, fit.json, register/,
// calibrate/, simulate/, ...), so it can be re-run on a finished or partial
// run. It (re)writes DIR/report/:
//   report.html   one self-contained file: tables and inline SVG figures, no network fetch
//   report.json   the numbers ("format": "respira-report", "version": 1)
//   *.csv         the tables (marker errors, surface distances, parameters, loop)
//   *.vtp         the registered subject with per-vertex error, the diaphragm per phase with
//                 point-to-surface distance (for ParaView)
// The errors compare three model states: generic (the generic model under the
// registration's similarity only), registered (the registration's final stage)
// and calibrated (the fitted scene simulated over the cycle, DIR/simulate/).
// Missing stages are not an error: what is absent is reported as a warning and
// left out of the tables.
#include <string>
#include <vector>

namespace respira::report {

struct ReportOptions {
  std::string title;   // the report's title; empty: fit.json's "title", else "respira fit report: <id>"
  bool IsValid(std::string* error) const;
};

struct ReportSummary {
  std::string html_path;              // DIR/report/report.html (empty if not written)
  std::vector<std::string> warnings;  // what the report could not show, and the stages' warnings
  bool ok = false;                    // report written
  std::string BriefReport() const;
};

// (Re)builds DIR/report/ from a fit run directory. Throws data_io::IoError
// naming the file (and JSON pointer) when a file is present but malformed.
ReportSummary BuildReport(const std::string& run_dir, const ReportOptions& options);

// report --cohort: one table (cohort_dir/report/) from cohort_dir/<id>/report/report.json of every
// subject. Body in src/cohort_report.cpp.
ReportSummary BuildCohortReport(const std::string& cohort_dir, const ReportOptions& options);

}  // namespace respira::report
