#pragma once
// SIGINT (Ctrl-C) and SIGTERM (kill, timeout, a batch system) ask a long
// command to stop at its next safe point: for `simulate`, the next step
// boundary, after which it writes a consistent run (monitors, frames, .pvd,
// summary.json saying "interrupted") and exits 128 + the signal (130, 143).
//
//   InterruptGuard interrupt;                 // handlers installed
//   while (work && !interrupt.Requested()) ...
//   if (interrupt.Requested()) return interrupt.ExitCode();
//
// While a guard lives, the first SIGINT or SIGTERM only sets a flag; a second
// one ends the process at once (the default action), for a user who does not
// want to wait. A signal that was ignored when the guard was made (nohup,
// `trap '' TERM`) stays ignored. The destructor restores the previous
// handlers. One guard at a time (the flag is process-wide).
namespace respira::apps {

class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

  // True once SIGINT or SIGTERM arrived (async-signal-safe flag).
  bool Requested() const;
  // The signal that arrived first (SIGINT, SIGTERM), 0 if none.
  int Signal() const;
  // "SIGINT", "SIGTERM", or "" if none.
  const char* SignalName() const;
  // 128 + Signal() (exit_codes.h), or 0 if none.
  int ExitCode() const;
};

}  // namespace respira::apps
