#include "interrupt.h"

#include <csignal>

#include "exit_codes.h"

namespace respira::apps {
namespace {

volatile std::sig_atomic_t g_signal = 0;
struct sigaction g_previous_int, g_previous_term;

extern "C" void OnInterruptSignal(int signal_number) {
  if (g_signal == 0) g_signal = signal_number;
  // A second signal of the same kind ends the process at once.
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  sigaction(signal_number, &dfl, nullptr);
}

void Install(int signal_number, struct sigaction* previous) {
  sigaction(signal_number, nullptr, previous);
  if (previous->sa_handler == SIG_IGN) return;  // keep ignoring it (nohup)
  struct sigaction sa {};
  sa.sa_handler = OnInterruptSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // a write in progress is not failed with EINTR
  sigaction(signal_number, &sa, nullptr);
}

}  // namespace

InterruptGuard::InterruptGuard() {
  g_signal = 0;
  Install(SIGINT, &g_previous_int);
  Install(SIGTERM, &g_previous_term);
}

InterruptGuard::~InterruptGuard() {
  sigaction(SIGINT, &g_previous_int, nullptr);
  sigaction(SIGTERM, &g_previous_term, nullptr);
}

bool InterruptGuard::Requested() const { return g_signal != 0; }

int InterruptGuard::Signal() const { return g_signal; }

const char* InterruptGuard::SignalName() const {
  switch (g_signal) {
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    default:
      return "";
  }
}

int InterruptGuard::ExitCode() const { return g_signal ? ExitCodeForSignal(g_signal) : 0; }

}  // namespace respira::apps
