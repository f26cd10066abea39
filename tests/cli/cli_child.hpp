// SPDX-License-Identifier: MIT
#pragma once
// Runs the built `rtmba` binary (RTMBA_CLI_PATH) as a child process with fork/exec, for the tests
// that signal it: stdout and stderr go to files in its directory, and its trace (the temporary
// file beside t.jsonl) shows how far the run has got.

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"
#include <fcntl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

namespace rtmba::test {

namespace fs = std::filesystem;

// A threaded agent in the paced world: 25 ticks a second, a step per tick; Mountain Car's first
// episode lasts hundreds of steps, so a stop after the first few lands mid-episode.
inline const std::vector<std::string> kThreadedRun{
    "run", "--agent", "texplore", "--env", "mcar",    "--actrate", "25",     "--episodes",
    "3",   "--seed",  "1",        "--out", "o.jsonl", "--trace",   "t.jsonl"};

// The binary running in `dir` with stdout and stderr to files there.
class Child {
 public:
  Child(const fs::path& dir, const std::vector<std::string>& args) : dir_(dir) {
    std::vector<std::string> all{RTMBA_CLI_PATH};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : all) {
      argv.push_back(a.data());
    }
    argv.push_back(nullptr);
    const std::string out = (dir / "stdout.txt").string();
    const std::string err = (dir / "stderr.txt").string();
    const std::string cwd = dir.string();
    pid_ = ::fork();
    REQUIRE(pid_ >= 0);
    if (pid_ == 0) {  // only async-signal-safe calls until exec
      const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (o < 0 || e < 0 || ::chdir(cwd.c_str()) != 0 || ::dup2(o, STDOUT_FILENO) < 0 ||
          ::dup2(e, STDERR_FILENO) < 0) {
        ::_exit(126);
      }
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
  }

  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  ~Child() {
    if (!status_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }

  [[nodiscard]] pid_t pid() const { return pid_; }

  // The trace as the run writes it: its temporary file beside t.jsonl.
  [[nodiscard]] fs::path trace_temp() const {
    return dir_ / (".t.jsonl.rtmba-" + std::to_string(pid_) + "-0.tmp");
  }

  // Waits (polling its trace, up to a minute) until the run has written `lines` whole steps.
  [[nodiscard]] bool wait_for_steps(std::size_t lines) const {
    using Clock = std::chrono::steady_clock;
    const auto give_up = Clock::now() + std::chrono::seconds(60);
    while (Clock::now() < give_up) {
      const std::string text = read_file(trace_temp());
      if (static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) >= lines) {
        return true;
      }
      if (::waitpid(pid_, nullptr, WNOHANG) == pid_) {
        status_ = -1;  // it ended by itself: not what the test wants
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // polling, not synchronising
    }
    return false;
  }

  // Waits for the exit; returns its exit code (-1 if killed by a signal).
  int wait() {
    int status = 0;
    REQUIRE(::waitpid(pid_, &status, 0) == pid_);
    status_ = status;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

 private:
  fs::path dir_;
  pid_t pid_ = -1;
  mutable std::optional<int> status_;
};

inline std::set<std::string> entries(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    names.insert(e.path().filename().string());
  }
  return names;
}

/// Stops a threaded run mid-episode with `sig` once it has traced 10 steps and checks the
/// graceful stop: exit code `code`, one line on stderr, the files whole and in place with the
/// partial episode last. Returns the seconds from kill(2) to the exit.
inline double check_graceful_stop(int sig, int code, const std::string& name) {
  using Clock = std::chrono::steady_clock;
  CAPTURE(name);
  const ScratchDir dir("signal_" + name);
  Child run(dir.path(), kThreadedRun);
  REQUIRE(run.wait_for_steps(10));
  const auto signalled = Clock::now();
  REQUIRE(::kill(run.pid(), sig) == 0);
  const int exit_code = run.wait();
  const double latency = std::chrono::duration<double>(Clock::now() - signalled).count();
  CHECK(exit_code == code);
  // One line on stderr naming the signal and the partial episode.
  const std::string err = read_file(dir.path() / "stderr.txt");
  CAPTURE(err);
  CHECK(std::count(err.begin(), err.end(), '\n') == 1);
  CHECK(err.find("rtmba run: stopped by " + name + ": trial 0, episode 0 ended") == 0);
  CHECK(err.find("partial episode") != std::string::npos);
  // The files are in place, the temporaries gone.
  CHECK(entries(dir.path()) ==
        std::set<std::string>{"o.jsonl", "t.jsonl", "stdout.txt", "stderr.txt"});
  // Every line is whole JSON; the last record is the partial episode, its steps those traced.
  const std::string out_text = read_file(dir.path() / "o.jsonl");
  const std::string trace_text = read_file(dir.path() / "t.jsonl");
  REQUIRE(!out_text.empty());
  REQUIRE(!trace_text.empty());
  CHECK(out_text.back() == '\n');
  CHECK(trace_text.back() == '\n');
  std::vector<nlohmann::json> out;
  for (const std::string& line : read_lines(dir.path() / "o.jsonl")) {
    REQUIRE_NOTHROW(out.push_back(nlohmann::json::parse(line)));
  }
  int traced = 0;
  for (const std::string& line : read_lines(dir.path() / "t.jsonl")) {
    nlohmann::json step;
    REQUIRE_NOTHROW(step = nlohmann::json::parse(line));
    CHECK(step.at("step") == traced);
    CHECK(step.at("episode") == 0);
    ++traced;
  }
  REQUIRE(out.size() == 2);  // the config line and the partial episode 0
  CHECK(out[0].at("type") == "config");
  const nlohmann::json& last = out[1];
  CHECK(last.at("type") == "episode");
  CHECK(last.at("episode") == 0);
  CHECK(last.at("stopped") == true);
  CHECK(last.at("terminal") == false);
  CHECK(last.at("steps") == traced);
  CHECK(traced >= 10);
  return latency;
}

}  // namespace rtmba::test
