// SPDX-License-Identifier: MIT
#pragma once
// Runs the built `rtmba` binary (RTMBA_CLI_PATH, defined by tests/CMakeLists.txt) in a fresh
// temporary directory and collects its exit code, stdout and stderr.

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <sys/wait.h>

#ifndef RTMBA_CLI_PATH
#error "RTMBA_CLI_PATH must name the rtmba binary"
#endif

namespace rtmba::test {

struct CliResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

inline std::vector<std::string> read_lines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    lines.push_back(line);
  }
  return lines;
}

/// Every line of a JSON-lines file, parsed.
inline std::vector<nlohmann::json> read_json_lines(const std::filesystem::path& p) {
  std::vector<nlohmann::json> out;
  for (const std::string& line : read_lines(p)) {
    out.push_back(nlohmann::json::parse(line));
  }
  return out;
}

/// A scratch directory, removed when the object goes.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() /
              ("rtmba_cli_test_" + name + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }

  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }

  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

  /// Runs `rtmba <args>` inside the directory.
  [[nodiscard]] CliResult run(const std::string& args) const {
    const std::string cmd = "cd '" + path_.string() + "' && '" + RTMBA_CLI_PATH + "' " + args +
                            " > cli_stdout.txt 2> cli_stderr.txt";
    const int status = std::system(cmd.c_str());
    CliResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = read_file(path_ / "cli_stdout.txt");
    r.err = read_file(path_ / "cli_stderr.txt");
    std::filesystem::remove(path_ / "cli_stdout.txt");
    std::filesystem::remove(path_ / "cli_stderr.txt");
    return r;
  }

 private:
  std::filesystem::path path_;
};

/// Runs `rtmba <args>` in `dir` and checks that it is refused as a usage error (exit code 2)
/// with `message` in its stderr; returns the result for further checks.
inline CliResult check_usage_error(const ScratchDir& dir,
                                   const std::string& args,
                                   const std::string& message) {
  CAPTURE(args);
  const CliResult r = dir.run(args);
  CAPTURE(r.err);
  CHECK(r.exit_code == 2);
  CHECK(r.err.find(message) != std::string::npos);
  return r;
}

/// Runs `rtmba run <args> --out ok.jsonl` in `dir`, requires exit code 0 and returns the lines.
inline std::vector<nlohmann::json> run_ok(const ScratchDir& dir, const std::string& args) {
  CAPTURE(args);
  const CliResult r = dir.run("run " + args + " --out ok.jsonl");
  CAPTURE(r.err);
  REQUIRE(r.exit_code == 0);
  return read_json_lines(dir.path() / "ok.jsonl");
}

}  // namespace rtmba::test
