// Register and Track: the stages in order (registration.h).
#include "respira/registration/registration.h"

namespace respira::registration {

RegistrationSummary Register(const RegistrationProblem& problem, const RegistrationOptions& options,
                             RegistrationResult* result) {
  RegistrationSummary summary;
  std::string error;
  if (!options.IsValid(&error)) {
    summary.message = "invalid options: " + error;
    return summary;
  }
  if (!problem.model || !result) {
    summary.message = "no model or no result";
    return summary;
  }
  result->x_subject = problem.model->x;
  summary.message = "not implemented yet";
  return summary;
}

RegistrationSummary Track(const RegistrationProblem& problem, const std::vector<MarkerFrame>& frames,
                          const RegistrationOptions& options, std::vector<RegistrationResult>* per_frame) {
  (void)frames;
  RegistrationSummary summary;
  if (per_frame) per_frame->clear();
  RegistrationResult r;
  return Register(problem, options, &r);
}

}  // namespace respira::registration
