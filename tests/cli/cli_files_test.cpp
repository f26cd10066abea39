// SPDX-License-Identifier: MIT
// The command's output files: written through a temporary file renamed into place, so a refused
// or failed run leaves every existing file as it was; --out and --trace told apart by identity;
// every error names the file and the OS reason, a write error at the first failed write.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"
#include <sys/stat.h>

using rtmba::test::CliResult;
using rtmba::test::read_file;
using rtmba::test::read_json_lines;
using rtmba::test::ScratchDir;

namespace fs = std::filesystem;

namespace {

const std::string kRun = "run --agent qlearner --env mcar --deterministic --episodes 2 --seed 1";

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

// The names in `dir` (the helper's capture files are already gone).
std::set<std::string> entries(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    names.insert(e.path().filename().string());
  }
  return names;
}

}  // namespace

TEST_CASE("cli files: a --trace that cannot be opened leaves an existing --out untouched",
          "[cli]") {
  ScratchDir dir("files_trace_open");
  write_text(dir.path() / "o.jsonl", "earlier results\n");
  const CliResult r = dir.run(kRun + " --out o.jsonl --trace missing/t.jsonl");
  CHECK(r.exit_code == 2);
  CAPTURE(r.err);
  CHECK(r.err == "rtmba run: cannot open --trace missing/t.jsonl: No such file or directory\n");
  CHECK(read_file(dir.path() / "o.jsonl") == "earlier results\n");
  CHECK(entries(dir.path()) == std::set<std::string>{"o.jsonl"});  // no temporary left behind
}

TEST_CASE("cli files: a run that fails while writing leaves an existing --out untouched", "[cli]") {
  // The trace's first write fails (ENOSPC), after --out's temporary got its config line.
  ScratchDir dir("files_trace_full");
  write_text(dir.path() / "o.jsonl", "earlier results\n");
  const CliResult r = dir.run(kRun + " --out o.jsonl --trace /dev/full");
  CHECK(r.exit_code == 1);
  CAPTURE(r.err);
  CHECK(r.err ==
        "rtmba run: writing --trace /dev/full failed at line 1: No space left on device\n");
  CHECK(read_file(dir.path() / "o.jsonl") == "earlier results\n");
  CHECK(entries(dir.path()) == std::set<std::string>{"o.jsonl"});
}

TEST_CASE("cli files: --out /dev/full is reported at its first write, naming file and reason",
          "[cli]") {
  ScratchDir dir("files_dev_full");
  // Line 1 is the config line: the run stops there, before any episode.
  const CliResult r = dir.run(kRun + " --out /dev/full --trace t.jsonl");
  CHECK(r.exit_code == 1);
  CAPTURE(r.err);
  CHECK(r.err == "rtmba run: writing --out /dev/full failed at line 1: No space left on device\n");
  CHECK(entries(dir.path()).empty());  // the trace's temporary is removed, no t.jsonl appears
}

TEST_CASE("cli files: the same file under two names is refused for --out and --trace", "[cli]") {
  ScratchDir dir("files_same");
  fs::create_directory(dir.path() / "sub");
  write_text(dir.path() / "old.jsonl", "earlier results\n");
  fs::create_symlink("old.jsonl", dir.path() / "link.jsonl");
  fs::create_hard_link(dir.path() / "old.jsonl", dir.path() / "hard.jsonl");
  const std::vector<std::pair<std::string, std::string>> pairs{
      {"new.jsonl", "./new.jsonl"},         // a new file, two spellings
      {"new.jsonl", "sub/../new.jsonl"},    // through a directory and back
      {"old.jsonl", "./old.jsonl"},         // an existing file
      {"old.jsonl", "link.jsonl"},          // through a symbolic link
      {"hard.jsonl", "old.jsonl"},          // a hard link: one inode
      {"-", "/dev/stdout"},                 // stdout by name (here a file the helper reads)
      {"-", "/proc/self/fd/1"},             // and by descriptor
      {"/dev/stdout", "/proc/self/fd/1"}};  // stdout twice, neither as -
  for (const auto& [out, trace] : pairs) {
    CAPTURE(out, trace);
    const CliResult r = dir.run(kRun + " --out " + out + " --trace " + trace);
    CHECK(r.exit_code == 2);
    CAPTURE(r.err);
    CHECK(r.err.find("rtmba run: --trace " + trace) == 0);
    CHECK(r.err.find(" is the same file as --out " + out) != std::string::npos);
    CHECK(r.out.empty());
    CHECK(read_file(dir.path() / "old.jsonl") == "earlier results\n");
    CHECK(entries(dir.path()) ==
          std::set<std::string>{"sub", "old.jsonl", "link.jsonl", "hard.jsonl"});
  }
  // Two different files are fine, and stdout may be the results while the trace is a file.
  const CliResult ok = dir.run(kRun + " --out - --trace t.jsonl");
  CHECK(ok.exit_code == 0);
  CHECK(std::count(ok.out.begin(), ok.out.end(), '\n') == 3);
}

TEST_CASE("cli files: every open error gives the OS reason and changes nothing", "[cli]") {
  ScratchDir dir("files_open_errors");
  write_text(dir.path() / "plain", "a file\n");
  fs::create_directory(dir.path() / "adir");
  const std::vector<std::pair<std::string, std::string>> cases{
      {"--out missing/o.jsonl", "cannot open --out missing/o.jsonl: No such file or directory"},
      {"--out adir", "cannot open --out adir: Is a directory"},
      {"--out plain/o.jsonl", "cannot open --out plain/o.jsonl: Not a directory"},
      {"--out o.jsonl --trace adir", "cannot open --trace adir: Is a directory"},
      {"--out o.jsonl --trace plain/t", "cannot open --trace plain/t: Not a directory"}};
  for (const auto& [args, message] : cases) {
    CAPTURE(args);
    const CliResult r = dir.run(kRun + " " + args);
    CHECK(r.exit_code == 2);
    CHECK(r.err == "rtmba run: " + message + "\n");
    CHECK(read_file(dir.path() / "plain") == "a file\n");
    CHECK(entries(dir.path()) == std::set<std::string>{"plain", "adir"});
  }
}

TEST_CASE("cli files: a finished run replaces the file in place, keeping its mode and links",
          "[cli]") {
  ScratchDir dir("files_replace");
  write_text(dir.path() / "o.jsonl", "earlier results\n");
  fs::permissions(dir.path() / "o.jsonl",
                  fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  fs::create_symlink("o.jsonl", dir.path() / "link.jsonl");
  const CliResult r = dir.run(kRun + " --out link.jsonl --trace t.jsonl");
  REQUIRE(r.exit_code == 0);
  CHECK(fs::is_symlink(dir.path() / "link.jsonl"));  // the link stays, its file is replaced
  const auto lines = read_json_lines(dir.path() / "o.jsonl");
  REQUIRE(lines.size() == 3);
  CHECK(lines[0].at("type") == "config");
  CHECK(lines[2].at("stopped") == false);
  CHECK(fs::status(dir.path() / "o.jsonl").permissions() ==
        (fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read));
  CHECK(entries(dir.path()) == std::set<std::string>{"o.jsonl", "link.jsonl", "t.jsonl"});
}

TEST_CASE("cli files: output names that are not UTF-8 work, the config line shows them replaced",
          "[cli]") {
  ScratchDir dir("files_utf8");
  const std::string out = "r\xff\xfe.jsonl";  // bytes no UTF-8 text contains
  const std::string trace = "t\xc3(.jsonl";   // a lead byte without its continuation
  const CliResult r = dir.run(kRun + " --out '" + out + "' --trace '" + trace + "'");
  CHECK(r.exit_code == 0);
  CAPTURE(r.err);
  CHECK(r.err.empty());
  REQUIRE(fs::exists(dir.path() / out));
  REQUIRE(fs::exists(dir.path() / trace));
  const auto lines = read_json_lines(dir.path() / out);
  REQUIRE(lines.size() == 3);
  CHECK(lines[0].at("out") == "r\xef\xbf\xbd\xef\xbf\xbd.jsonl");  // each bad byte: U+FFFD
  CHECK(lines[0].at("trace") == "t\xef\xbf\xbd(.jsonl");
  CHECK(
      read_json_lines(dir.path() / trace).size() ==
      static_cast<std::size_t>(lines[1].at("steps").get<int>() + lines[2].at("steps").get<int>()));
  // An open error names the file with its bytes as given.
  const CliResult bad = dir.run(kRun + " --out 'missing/" + out + "'");
  CHECK(bad.exit_code == 2);
  CHECK(bad.err == "rtmba run: cannot open --out missing/" + out + ": No such file or directory\n");
}
