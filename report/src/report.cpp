// BuildReport: collect the run directory's numbers, then write them.
#include "respira/report/report.h"

#include <sstream>

#include "report_data.h"
#include "respira/data_io/error.h"

namespace respira::report {

bool ReportOptions::IsValid(std::string* error) const {
  if (!(percentile > 0.0 && percentile <= 100.0)) {
    if (error) *error = "percentile must be in (0, 100], got " + std::to_string(percentile);
    return false;
  }
  return true;
}

std::string ReportSummary::BriefReport() const {
  std::ostringstream s;
  s << (ok ? "report written: " + html_path : std::string("report not written"));
  if (!warnings.empty()) s << " (" << warnings.size() << " warning" << (warnings.size() == 1 ? "" : "s") << ")";
  return s.str();
}

ReportSummary BuildReport(const std::string& run_dir, const ReportOptions& options) {
  std::string error;
  if (!options.IsValid(&error)) throw data_io::IoError(run_dir, "report options", error);
  const ReportData data = CollectReportData(run_dir, options);
  ReportSummary summary;
  summary.html_path = WriteReport(run_dir + "/report", data);
  summary.warnings = data.warnings;
  summary.ok = true;
  return summary;
}

}  // namespace respira::report
