// SPDX-License-Identifier: MIT
#pragma once
// The command's output files, written transactionally: a regular file (or a new one) is written
// through a temporary file beside it and renamed into place by commit(), so a refused or failed
// run leaves an existing file untouched; stdout, a device or a FIFO is written in place as a
// stream. Every line is one write(2) call, checked at once.

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace rtmba::cli {

/// An output file could not be opened, written, committed or told apart from another one; the
/// message names the option, the file and the OS reason.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One output of the run (`--out`, `--trace`): where it goes, checked before anything is opened.
struct OutputTarget {
  std::string option;  ///< "--out", "--trace": for the messages
  std::string name;    ///< as given ("-" = stdout)
  /// Written in place (stdout, a device, a FIFO: an existing file that is not a regular file);
  /// else through a temporary file renamed onto `path`.
  bool stream = false;
  bool to_stdout = false;  ///< the stream is file descriptor 1
  std::string path;        ///< the file renamed onto (its links resolved) or opened in place
  /// The file's identity if it exists (st_dev, st_ino); a new file is known by `path` alone.
  std::optional<std::pair<std::uint64_t, std::uint64_t>> identity;
  bool exists = false;  ///< a regular file exists at `path` (the temporary takes its mode)
};

/// Resolves `name` for `option` without creating, truncating or opening anything for writing:
/// "-" (and any name of the file stdout already is, e.g. /dev/stdout) is stdout; an existing
/// regular file must be writable and is replaced through a temporary file; a new file needs an
/// existing directory. Throws OutputError naming the option, the file and the OS reason.
OutputTarget resolve_output(const std::string& option, const std::string& name);

/// Throws OutputError if two of `targets` are the same file under different names (by identity
/// for existing files, by resolved directory and name for new ones, stdout by its descriptor).
void check_distinct(const std::vector<OutputTarget>& targets);

/// An opened output: lines go to a temporary file (or to the stream) until commit() renames it
/// into place; destroyed uncommitted, it removes the temporary and the target is unchanged.
///
/// @par Thread safety
/// Single-thread: one thread writes and commits. temp_path() is fixed from construction on, for
/// a signal handler that discards the temporaries when the process must exit at once.
class OutputFile {
 public:
  /// Opens `target` (creates its temporary; opens a stream in place). Throws OutputError.
  explicit OutputFile(OutputTarget target);
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  OutputFile(OutputFile&&) = delete;
  OutputFile& operator=(OutputFile&&) = delete;
  ~OutputFile();

  /// Writes `line` and a newline in one write(2) call (retried after a partial write), so a
  /// killed process never leaves a torn line behind a whole one. Throws OutputError naming the
  /// file, the line and the OS reason at the first write that fails.
  void write_line(std::string line);

  /// Makes the output final: flushes the temporary to disk, closes it and renames it onto the
  /// target (a stream is closed, stdout left open). Throws OutputError; then the target is
  /// unchanged.
  void commit();

  /// The temporary file ("" for a stream).
  [[nodiscard]] const std::string& temp_path() const { return temp_; }

  [[nodiscard]] const OutputTarget& target() const { return target_; }

  /// Lines written so far.
  [[nodiscard]] std::int64_t lines() const { return lines_; }

 private:
  [[nodiscard]] std::string describe() const;
  void discard() noexcept;

  OutputTarget target_;
  std::string temp_;  ///< the temporary file beside the target; empty for a stream
  int fd_ = -1;       ///< -1 once closed
  std::int64_t lines_ = 0;
  bool committed_ = false;
};

/// `errno`'s reason ("No space left on device"), for the messages.
std::string os_reason(int err);

}  // namespace rtmba::cli
