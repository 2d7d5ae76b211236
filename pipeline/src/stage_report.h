#pragma once
// The report stage of RunFit (fit.cpp), apart because it calls the report
// module (respira::report::BuildReport) when that module is built, and is
// recorded as skipped otherwise.
#include <functional>
#include <string>

#include "respira/pipeline/fit.h"

namespace respira::pipeline {

// Builds run_dir/report/ (unless its .stage.json holds `hash` and !rerun),
// writes its .stage.json last and appends the stage to *summary. Returns
// false if the stage failed or a stop was requested before it ran.
bool RunReportStage(const std::string& run_dir, const std::string& title, const std::string& hash, bool rerun,
                    FitSummary* summary,
                    const std::function<void(const std::string&, const std::string&)>& emit,
                    const std::function<bool()>& stop_requested);

}  // namespace respira::pipeline
