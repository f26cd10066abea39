// SPDX-License-Identifier: MIT
#include "cli/output_file.hpp"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <utility>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace rtmba::cli {
namespace {

// A temporary file's name keeps at most this many bytes of the target's name, so that it fits
// NAME_MAX (255) with its prefix and suffix.
constexpr std::size_t kMaxTempStem = 200;

std::pair<std::uint64_t, std::uint64_t> identity_of(const struct stat& st) {
  return {static_cast<std::uint64_t>(st.st_dev), static_cast<std::uint64_t>(st.st_ino)};
}

// realpath(3) of `name`; nullopt with errno set if it fails.
std::optional<std::string> real_path(const std::string& name) {
  const std::unique_ptr<char, decltype(&std::free)> real(::realpath(name.c_str(), nullptr),
                                                         &std::free);
  if (!real) {
    return std::nullopt;
  }
  return std::string(real.get());
}

}  // namespace

std::string os_reason(int err) {
  return std::strerror(err);  // NOLINT(concurrency-mt-unsafe): the command's one thread
}

OutputTarget resolve_output(const std::string& option, const std::string& name) {
  OutputTarget t;
  t.option = option;
  t.name = name;
  const auto fail = [&](int err) {
    return OutputError("cannot open " + option + " " + name + ": " + os_reason(err));
  };

  struct stat out_st {};

  const bool have_stdout = ::fstat(STDOUT_FILENO, &out_st) == 0;
  const int stdout_err = errno;
  if (name == "-") {
    if (!have_stdout) {
      throw OutputError("cannot write " + option + " - (stdout): " + os_reason(stdout_err));
    }
    t.stream = true;
    t.to_stdout = true;
    t.path = "stdout";
    t.identity = identity_of(out_st);
    return t;
  }

  struct stat st {};

  if (::stat(name.c_str(), &st) == 0) {
    t.identity = identity_of(st);
    if (have_stdout && t.identity == identity_of(out_st)) {
      t.stream = true;  // /dev/stdout, /proc/self/fd/1 or the file stdout was redirected to
      t.to_stdout = true;
      t.path = "stdout";
      return t;
    }
    if (S_ISDIR(st.st_mode)) {
      throw fail(EISDIR);
    }
    if (!S_ISREG(st.st_mode)) {
      t.stream = true;  // a device or a FIFO: written in place
      t.path = name;
      return t;
    }
    // Writable? Opened without O_TRUNC and closed at once, so nothing changes.
    const int fd = ::open(name.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
    if (fd < 0) {
      throw fail(errno);
    }
    ::close(fd);
    const auto real = real_path(name);
    if (!real) {
      throw fail(errno);
    }
    t.path = *real;  // through any symbolic link: the link stays, its file is replaced
    t.exists = true;
    return t;
  }
  const int err = errno;
  if (err != ENOENT) {
    throw fail(err);
  }

  struct stat lst {};

  if (::lstat(name.c_str(), &lst) == 0) {
    throw OutputError("cannot open " + option + " " + name +
                      ": it is a symbolic link to a file that does not exist");
  }
  const std::filesystem::path p(name);
  if (!p.has_filename()) {
    throw fail(ENOENT);  // "dir/" naming a directory that does not exist
  }
  const std::string dir = p.has_parent_path() ? p.parent_path().string() : std::string(".");

  struct stat dst {};

  if (::stat(dir.c_str(), &dst) != 0) {
    throw fail(errno);
  }
  if (!S_ISDIR(dst.st_mode)) {
    throw fail(ENOTDIR);
  }
  const auto real_dir = real_path(dir);
  if (!real_dir) {
    throw fail(errno);
  }
  t.path = (std::filesystem::path(*real_dir) / p.filename()).string();
  return t;
}

void check_distinct(const std::vector<OutputTarget>& targets) {
  for (std::size_t i = 0; i < targets.size(); ++i) {
    for (std::size_t j = i + 1; j < targets.size(); ++j) {
      const OutputTarget& a = targets[i];
      const OutputTarget& b = targets[j];
      const bool same = (a.identity && b.identity)
                            ? *a.identity == *b.identity
                            : (!a.identity && !b.identity && a.path == b.path);
      if (same) {
        const auto show = [](const OutputTarget& t) {
          return t.option + " " + t.name + (t.to_stdout ? " (stdout)" : "");
        };
        throw OutputError(show(b) + " is the same file as " + show(a) +
                          ", expected two different files");
      }
    }
  }
}

OutputFile::OutputFile(OutputTarget target) : target_(std::move(target)) {
  if (target_.to_stdout) {
    std::cout.flush();  // nothing the stream buffered may follow our lines
    fd_ = STDOUT_FILENO;
    return;
  }
  if (target_.stream) {
    fd_ = ::open(target_.path.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC | O_NOCTTY);
    if (fd_ < 0) {
      throw OutputError("cannot open " + describe() + ": " + os_reason(errno));
    }
    return;
  }
  const std::filesystem::path final_path(target_.path);
  const std::string stem = final_path.filename().string().substr(0, kMaxTempStem);
  const std::string prefix =
      (final_path.parent_path() / ("." + stem + ".rtmba-" + std::to_string(::getpid()) + "-"))
          .string();
  // O_EXCL: a name some other process holds is skipped, never truncated.
  for (int n = 0; fd_ < 0; ++n) {
    temp_ = prefix + std::to_string(n) + ".tmp";
    fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOCTTY, 0666);
    if (fd_ < 0 && (errno != EEXIST || n == 99)) {
      const int err = errno;
      const std::string temp = std::exchange(temp_, std::string());
      throw OutputError("cannot open " + describe() + ": cannot create the temporary file " + temp +
                        " beside it: " + os_reason(err));
    }
  }
  if (target_.exists) {
    // The replacement keeps the mode of the file it replaces.
    struct stat st {};

    if (::stat(target_.path.c_str(), &st) != 0 || ::fchmod(fd_, st.st_mode & 07777) != 0) {
      const int err = errno;
      discard();
      throw OutputError("cannot open " + describe() +
                        ": cannot give its temporary file its mode: " + os_reason(err));
    }
  }
}

OutputFile::~OutputFile() {
  if (!committed_) {
    discard();
  }
}

std::string OutputFile::describe() const {
  return target_.option + " " + target_.name;
}

void OutputFile::write_line(std::string line) {
  line.push_back('\n');
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0) {
      throw OutputError("writing " + describe() + " failed at line " + std::to_string(lines_ + 1) +
                        ": " + (n < 0 ? os_reason(errno) : std::string("the write wrote nothing")));
    }
    done += static_cast<std::size_t>(n);
  }
  ++lines_;
}

void OutputFile::commit() {
  if (target_.to_stdout) {
    committed_ = true;
    return;
  }
  const int fd = std::exchange(fd_, -1);
  if (::close(fd) != 0) {
    const int err = errno;
    discard();
    throw OutputError("writing " + describe() + " failed: " + os_reason(err));
  }
  if (!target_.stream && ::rename(temp_.c_str(), target_.path.c_str()) != 0) {
    const int err = errno;
    discard();
    throw OutputError("cannot rename " + temp_ + " onto " + describe() + ": " + os_reason(err));
  }
  committed_ = true;
}

void OutputFile::discard() noexcept {
  if (fd_ >= 0 && !target_.to_stdout) {
    ::close(fd_);
  }
  fd_ = -1;
  if (!temp_.empty()) {
    ::unlink(temp_.c_str());
  }
}

}  // namespace rtmba::cli
