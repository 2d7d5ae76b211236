// BuildCohortReport: the cohort table (issue 11, section 4). Owner: the cohort
// helper fills this body; until then it says so instead of writing a table.
#include "respira/report/report.h"

namespace respira::report {

ReportSummary BuildCohortReport(const std::string& cohort_dir, const ReportOptions& /*options*/) {
  ReportSummary summary;
  summary.warnings.push_back(cohort_dir + ": the cohort report is not implemented yet");
  return summary;
}

}  // namespace respira::report
