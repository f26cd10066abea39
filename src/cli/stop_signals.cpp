// SPDX-License-Identifier: MIT
#include "cli/stop_signals.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>
#include <utility>

#include <fcntl.h>
#include <sched.h>
#include <unistd.h>

namespace rtmba::cli {
namespace {

// The handler's state. A signal handler can reach only globals; each is a lock-free atomic.
std::atomic<bool> g_active{false};   // a StopSignals exists
std::atomic<int> g_first_signal{0};  // the first signal of the run, 0 if none
std::atomic<int> g_pipe_write{-1};   // the watcher's pipe (non-blocking write end)
std::atomic<int> g_in_handler{0};    // handlers running now (the destructor waits for none)
// The temporary files a second signal removes: a null-terminated array, or null.
std::atomic<const char* const*> g_discard{nullptr};

static_assert(std::atomic<int>::is_always_lock_free && std::atomic<bool>::is_always_lock_free &&
                  std::atomic<const char* const*>::is_always_lock_free,
              "the signal handler needs lock-free atomics");

void write_stderr(const char* text) {
  const ssize_t n = ::write(STDERR_FILENO, text, std::strlen(text));
  static_cast<void>(n);  // nothing to be done if stderr is gone
}

const char* signal_name(int sig) {
  return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "signal";
}

// Only async-signal-safe calls (write, unlink, _exit, strlen) and lock-free atomics.
extern "C" void on_stop_signal(int sig) {
  const int saved_errno = errno;
  g_in_handler.fetch_add(1);
  int first = 0;
  if (g_first_signal.compare_exchange_strong(first, sig)) {
    const auto byte = static_cast<unsigned char>(sig);
    const ssize_t n = ::write(g_pipe_write.load(), &byte, 1);
    static_cast<void>(n);  // the pipe holds at most two bytes: it cannot be full
    g_in_handler.fetch_sub(1);
    errno = saved_errno;
    return;
  }
  // A second signal: exit now, removing the temporaries so that no output is half-replaced.
  if (const char* const* paths = g_discard.load()) {
    for (; *paths != nullptr; ++paths) {
      ::unlink(*paths);
    }
  }
  write_stderr("rtmba run: ");
  write_stderr(signal_name(sig));
  write_stderr(
      " again: exiting at once; outputs not yet in place are discarded, existing files "
      "unchanged\n");
  ::_exit(StopSignals::exit_code(first));
}

}  // namespace

StopSignals::StopSignals(std::stop_source source) : source_(std::move(source)) {
  if (g_active.exchange(true)) {
    throw std::logic_error("StopSignals: another one is already installed");
  }
  if (::pipe2(pipe_, O_CLOEXEC) != 0) {
    const int err = errno;
    g_active.store(false);
    throw std::system_error(err, std::generic_category(), "StopSignals: pipe2");
  }
  const int flags = ::fcntl(pipe_[1], F_GETFL);
  ::fcntl(pipe_[1], F_SETFL, flags | O_NONBLOCK);
  g_first_signal.store(0);
  g_pipe_write.store(pipe_[1]);
  try {
    watcher_ = std::thread([this] { watch(); });
  } catch (...) {
    ::close(pipe_[0]);
    ::close(pipe_[1]);
    g_pipe_write.store(-1);
    g_active.store(false);
    throw;
  }

  struct sigaction sa {};

  sa.sa_handler = on_stop_signal;
  sa.sa_flags = SA_RESTART;  // the run's blocking calls go on after the handler
  sigemptyset(&sa.sa_mask);
  sigaddset(&sa.sa_mask, SIGINT);
  sigaddset(&sa.sa_mask, SIGTERM);
  ::sigaction(SIGINT, &sa, &old_int_);
  ::sigaction(SIGTERM, &sa, &old_term_);
}

StopSignals::~StopSignals() {
  ::sigaction(SIGINT, &old_int_, nullptr);
  ::sigaction(SIGTERM, &old_term_, nullptr);
  while (g_in_handler.load() != 0) {
    ::sched_yield();  // a handler that started before the restore finishes its one write
  }
  g_discard.store(nullptr);
  const unsigned char quit = 0;
  while (::write(pipe_[1], &quit, 1) < 0 && errno == EINTR) {
  }
  watcher_.join();
  g_pipe_write.store(-1);
  ::close(pipe_[0]);
  ::close(pipe_[1]);
  g_active.store(false);
}

void StopSignals::discard_on_exit(std::vector<std::string> paths) {
  if (!discard_c_.empty()) {
    throw std::logic_error("StopSignals::discard_on_exit: called twice");
  }
  discard_ = std::move(paths);
  for (const std::string& p : discard_) {
    discard_c_.push_back(p.c_str());
  }
  discard_c_.push_back(nullptr);
  g_discard.store(discard_c_.data());
}

int StopSignals::signal() {
  return g_first_signal.load();
}

void StopSignals::watch() {
  for (;;) {
    unsigned char byte = 0;
    const ssize_t n = ::read(pipe_[0], &byte, 1);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0 || byte == 0) {
      return;  // the destructor's quit byte
    }
    source_.request_stop();
  }
}

}  // namespace rtmba::cli
