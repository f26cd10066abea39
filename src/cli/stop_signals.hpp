// SPDX-License-Identifier: MIT
#pragma once
// SIGINT and SIGTERM as a stop request: the first ends the run gracefully (its stop_source is
// requested, the run ends at its next step and writes what it has); a second exits at once.

#include <atomic>
#include <csignal>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

namespace rtmba::cli {

/// While alive, SIGINT and SIGTERM request a stop of `source` instead of killing the process.
///
/// The handler only records the signal and writes its number into a pipe, which a thread of this
/// object reads to call `source.request_stop()` (request_stop is not async-signal-safe). A second
/// signal, while the run is still ending, exits at once from the handler: it removes the
/// temporary files named by discard_on_exit() (an existing output stays as it was), prints one
/// line on stderr and calls _exit(exit_code(first signal)). At most one StopSignals exists at a
/// time (the handlers are the process's); the destructor restores the previous handlers.
///
/// @par Thread safety
/// Construct, call discard_on_exit() and destroy on one thread; signal() may be read from any.
class StopSignals {
 public:
  /// Installs the handlers. Throws std::logic_error if another StopSignals exists,
  /// std::system_error if the pipe, the thread or a handler cannot be made.
  explicit StopSignals(std::stop_source source);
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  StopSignals(StopSignals&&) = delete;
  StopSignals& operator=(StopSignals&&) = delete;
  ~StopSignals();

  /// The files a second signal removes before it exits (the outputs' temporaries). Call at most
  /// once, before the run starts.
  void discard_on_exit(std::vector<std::string> paths);

  /// The first signal received (SIGINT, SIGTERM), or 0 if none.
  [[nodiscard]] static int signal();

  /// The exit code of a run a signal ended: 128 + the signal number (130 for SIGINT, 143 for
  /// SIGTERM), the shell's convention.
  [[nodiscard]] static int exit_code(int sig) { return 128 + sig; }

 private:
  void watch();

  std::stop_source source_;             // requested by the watcher thread only; immutable otherwise
  std::vector<std::string> discard_;    // written once by discard_on_exit() before the handler
                                        // may read it (published through an atomic pointer)
  std::vector<const char*> discard_c_;  // discard_'s c_str()s, in the same way

  struct sigaction old_int_ {};  // the constructing thread's only

  struct sigaction old_term_ {};  // the constructing thread's only

  int pipe_[2] = {-1, -1};  // fds fixed from construction on; written by the handler and the
                            // destructor, read by the watcher thread
  std::thread watcher_;     // the constructing thread's only
};

}  // namespace rtmba::cli
