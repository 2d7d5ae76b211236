#pragma once
// The exit codes of every `respira` command, in one place (README.md lists
// them for users). Commands return these from their runner; main() maps
// parse errors and exceptions onto them.
//
//   0    success
//   1    internal error (a bug: an unexpected exception)
//   2    bad input or usage: a malformed file or option, an unknown command,
//        a refused output directory, a run that would write too much
//   3    an unstable or failed simulation (outputs up to the last good step)
//   4    a fit that did not converge or whose result is poor (fit commands)
//   130  interrupted by SIGINT (Ctrl-C); 143 interrupted by SIGTERM: 128 + the
//        signal number, as a shell reports a process killed by it
namespace respira::apps {

enum ExitCode : int {
  kExitSuccess = 0,
  kExitInternalError = 1,
  kExitBadInput = 2,
  kExitSimulationFailed = 3,
  kExitFitPoor = 4,
  kExitInterruptedBase = 128,  // + the signal number: 130 SIGINT, 143 SIGTERM
};

// The exit code of a run stopped by `signal_number` (SIGINT: 130, SIGTERM: 143).
constexpr int ExitCodeForSignal(int signal_number) { return kExitInterruptedBase + signal_number; }

}  // namespace respira::apps
