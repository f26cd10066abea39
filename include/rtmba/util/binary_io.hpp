// SPDX-License-Identifier: MIT
#pragma once

/// @file
/// @brief The binary I/O layer of checkpoints (docs/checkpoints.md): a little-endian writer, a
/// bounds-checked reader that never trusts a length or count from its input, CRC-32, generator
/// state, and a crash-safe file write (temporary file, fsync, rename, directory fsync).

#include <array>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>
#include <vector>

#include <boost/crc.hpp>

#include <rtmba/types.hpp>
#include <rtmba/util/random.hpp>

#include <fcntl.h>
#include <unistd.h>

namespace rtmba {

namespace detail {
/// @brief The OS's text for the error number `err` (thread-safe, unlike std::strerror).
[[nodiscard]] inline std::string os_reason(int err) {
  return std::generic_category().message(err);
}
}  // namespace detail

/// @brief The words of a generator state in a checkpoint: std::mt19937_64's 312 state words and
/// its position.
inline constexpr std::size_t kRngStateWords = 313;

static_assert(std::endian::native == std::endian::little,
              "checkpoints are written little-endian; a big-endian port needs byte swaps here");

/// @brief Thrown for a checkpoint that cannot be read: truncated, corrupt, or of another format,
/// type or size than expected. The message names the value found and the limit or the expected
/// value.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// @brief CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320: boost::crc_32_type) of `data`,
/// continuing from `crc` (0 for a fresh checksum).
[[nodiscard]] inline std::uint32_t crc32(std::span<const std::uint8_t> data,
                                         std::uint32_t crc = 0) noexcept {
  // Boost.CRC takes the initial remainder unreflected: continuing from a checksum `crc` starts
  // from ~crc with its bits reversed (0xFFFFFFFF, the standard start, for crc = 0).
  std::uint32_t start = 0;
  for (std::uint32_t rem = ~crc, bit = 0; bit < 32; ++bit, rem >>= 1U) {
    start = (start << 1U) | (rem & 1U);
  }
  boost::crc_32_type c(start);
  c.process_bytes(data.data(), data.size());
  return c.checksum();
}

/// @brief Appends little-endian values to a byte buffer.
///
/// @par Thread safety
/// Thread-compatible.
class BinaryWriter {
 public:
  /// @brief Appends one unsigned byte.
  void u8(std::uint8_t v) { bytes_.push_back(v); }

  /// @brief Appends a bool as one byte (0 or 1).
  void boolean(bool v) { u8(v ? 1U : 0U); }

  /// @brief Appends a 32-bit unsigned integer.
  void u32(std::uint32_t v) { raw(v); }

  /// @brief Appends a 64-bit unsigned integer.
  void u64(std::uint64_t v) { raw(v); }

  /// @brief Appends a 32-bit signed integer.
  void i32(std::int32_t v) { raw(v); }

  /// @brief Appends a 64-bit signed integer.
  void i64(std::int64_t v) { raw(v); }

  /// @brief Appends a double (its IEEE-754 bits, so every value, NaN included, round-trips).
  void f64(double v) { raw(v); }

  /// @brief Appends a count or size as 64 bits.
  void size(std::size_t n) { u64(static_cast<std::uint64_t>(n)); }

  /// @brief Appends a string: its length (64 bits), then its bytes.
  void string(std::string_view s) {
    size(s.size());
    bytes_.insert(bytes_.end(), s.begin(), s.end());
  }

  /// @brief Appends doubles back to back (no count: write it first).
  void f64s(std::span<const double> v) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(v.data());  // NOLINT: byte view
    bytes_.insert(bytes_.end(), p, p + v.size_bytes());
  }

  /// @brief Appends raw bytes.
  void bytes(std::span<const std::uint8_t> b) { bytes_.insert(bytes_.end(), b.begin(), b.end()); }

  /// @brief Overwrites 4 bytes at `pos` (written before) with `v`: patches a length or checksum.
  void patch_u32(std::size_t pos, std::uint32_t v) {
    if (pos + sizeof v > bytes_.size()) {
      throw std::out_of_range("BinaryWriter::patch_u32: position " + std::to_string(pos) +
                              " is outside the " + std::to_string(bytes_.size()) +
                              " bytes written");
    }
    std::memcpy(bytes_.data() + pos, &v, sizeof v);
  }

  /// @brief Overwrites 8 bytes at `pos` (written before) with `v`.
  void patch_u64(std::size_t pos, std::uint64_t v) {
    if (pos + sizeof v > bytes_.size()) {
      throw std::out_of_range("BinaryWriter::patch_u64: position " + std::to_string(pos) +
                              " is outside the " + std::to_string(bytes_.size()) +
                              " bytes written");
    }
    std::memcpy(bytes_.data() + pos, &v, sizeof v);
  }

  /// @brief The number of bytes written so far.
  [[nodiscard]] std::size_t position() const { return bytes_.size(); }

  /// @brief The bytes written.
  [[nodiscard]] const std::vector<std::uint8_t>& data() const { return bytes_; }

  /// @brief Takes the bytes written (the writer is left empty).
  [[nodiscard]] std::vector<std::uint8_t> take() { return std::move(bytes_); }

 private:
  template <class T>
  void raw(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    std::uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    bytes_.insert(bytes_.end(), b, b + sizeof(T));
  }

  std::vector<std::uint8_t> bytes_;
};

/// @brief Reads little-endian values from a byte span, checking every read against the bytes
/// left and every count or length against both the bytes left and a stated limit.
///
/// Every failure throws CheckpointError naming what was read (`what`), the value found and the
/// limit; the reader never allocates for a count before checking that the remaining input can
/// hold that many items, so a corrupt count cannot make a caller allocate more than a small
/// multiple of the input's size.
///
/// @par Thread safety
/// Thread-compatible.
class BinaryReader {
 public:
  /// @brief A reader of `data` (which must outlive it); `context` prefixes every message
  /// ("checkpoint 'run.ckpt'").
  explicit BinaryReader(std::span<const std::uint8_t> data, std::string context = "checkpoint")
      : data_(data), context_(std::move(context)) {}

  /// @brief One unsigned byte.
  std::uint8_t u8(std::string_view what) { return raw<std::uint8_t>(what); }

  /// @brief A bool; any byte but 0 or 1 is refused.
  bool boolean(std::string_view what) {
    const std::uint8_t b = u8(what);
    if (b > 1) {
      fail(std::string(what) + " is " + std::to_string(b) + ", expected 0 or 1");
    }
    return b == 1;
  }

  /// @brief A 32-bit unsigned integer.
  std::uint32_t u32(std::string_view what) { return raw<std::uint32_t>(what); }

  /// @brief A 64-bit unsigned integer.
  std::uint64_t u64(std::string_view what) { return raw<std::uint64_t>(what); }

  /// @brief A 32-bit signed integer.
  std::int32_t i32(std::string_view what) { return raw<std::int32_t>(what); }

  /// @brief A 64-bit signed integer.
  std::int64_t i64(std::string_view what) { return raw<std::int64_t>(what); }

  /// @brief A 32-bit signed integer in [lo, hi].
  std::int32_t i32_in(std::string_view what, std::int32_t lo, std::int32_t hi) {
    const std::int32_t v = i32(what);
    if (v < lo || v > hi) {
      fail(std::string(what) + " is " + std::to_string(v) + ", expected " + std::to_string(lo) +
           " to " + std::to_string(hi));
    }
    return v;
  }

  /// @brief A 64-bit signed integer in [lo, hi].
  std::int64_t i64_in(std::string_view what, std::int64_t lo, std::int64_t hi) {
    const std::int64_t v = i64(what);
    if (v < lo || v > hi) {
      fail(std::string(what) + " is " + std::to_string(v) + ", expected " + std::to_string(lo) +
           " to " + std::to_string(hi));
    }
    return v;
  }

  /// @brief A 32-bit unsigned integer in [lo, hi] (bounds given as 64-bit signed).
  std::int64_t i64_in_u32(std::string_view what, std::int64_t lo, std::int64_t hi) {
    const auto v = static_cast<std::int64_t>(u32(what));
    if (v < lo || v > hi) {
      fail(std::string(what) + " is " + std::to_string(v) + ", expected " + std::to_string(lo) +
           " to " + std::to_string(hi));
    }
    return v;
  }

  /// @brief A double, any bit pattern.
  double f64(std::string_view what) { return raw<double>(what); }

  /// @brief A finite double.
  double finite(std::string_view what) {
    const double v = f64(what);
    if (!std::isfinite(v)) {
      std::ostringstream os;
      os << what << " is " << v << ", expected a finite number";
      fail(os.str());
    }
    return v;
  }

  /// @brief A count of items that each take at least `min_item_bytes` bytes of the input, at
  /// most `limit`: refused if above the limit or if the bytes left cannot hold that many items.
  std::size_t count(std::string_view what, std::uint64_t limit, std::size_t min_item_bytes) {
    const std::uint64_t n = u64(what);
    if (n > limit) {
      fail(std::string(what) + " is " + std::to_string(n) + ", more than the limit of " +
           std::to_string(limit));
    }
    if (min_item_bytes > 0 && n > remaining() / min_item_bytes) {
      fail(std::string(what) + " is " + std::to_string(n) + " items of at least " +
           std::to_string(min_item_bytes) + " bytes, but only " + std::to_string(remaining()) +
           " bytes are left");
    }
    return static_cast<std::size_t>(n);
  }

  /// @brief A count that must equal `expected` exactly.
  void expect_count(std::string_view what, std::uint64_t expected) {
    const std::uint64_t n = u64(what);
    if (n != expected) {
      fail(std::string(what) + " is " + std::to_string(n) + ", expected " +
           std::to_string(expected));
    }
  }

  /// @brief A string of at most `limit` bytes.
  std::string string(std::string_view what, std::size_t limit) {
    const std::size_t n = count(what, limit, 1);
    std::string s(reinterpret_cast<const char*>(data_.data() + pos_), n);  // NOLINT: byte view
    pos_ += n;
    return s;
  }

  /// @brief `n` doubles into `out` (resized; `n` must have been checked with count()).
  void f64s(std::string_view what, std::size_t n, std::vector<double>& out) {
    need(what, n, sizeof(double));
    out.resize(n);
    if (n == 0) {
      return;  // an empty vector's data() may be null, which memcpy must not get
    }
    std::memcpy(out.data(), data_.data() + pos_, n * sizeof(double));
    pos_ += n * sizeof(double);
  }

  /// @brief The next `n` bytes, unread so far (checked against the bytes left).
  std::span<const std::uint8_t> bytes(std::string_view what, std::size_t n) {
    need(what, n, 1);
    const auto out = data_.subspan(pos_, n);
    pos_ += n;
    return out;
  }

  /// @brief Throws unless every byte has been read.
  void expect_end(std::string_view what) const {
    if (remaining() != 0) {
      fail(std::string(what) + ": " + std::to_string(remaining()) +
           " bytes are left over after the last field");
    }
  }

  /// @brief Reads a setting saved as a signed integer; refuses it unless it equals `own`.
  void same_i64(std::string_view what, std::int64_t own) {
    const std::int64_t v = i64(what);
    if (v != own) {
      mismatch(what, std::to_string(v), std::to_string(own));
    }
  }

  /// @brief Reads a setting saved as an unsigned integer; refuses it unless it equals `own`.
  void same_u64(std::string_view what, std::uint64_t own) {
    const std::uint64_t v = u64(what);
    if (v != own) {
      mismatch(what, std::to_string(v), std::to_string(own));
    }
  }

  /// @brief Reads a setting saved as a double; refuses it unless it has the bits of `own`.
  void same_f64(std::string_view what, double own) {
    const double v = f64(what);
    if (std::bit_cast<std::uint64_t>(v) != std::bit_cast<std::uint64_t>(own)) {
      std::ostringstream a;
      std::ostringstream b;
      a.precision(17);
      b.precision(17);
      a << v;
      b << own;
      mismatch(what, a.str(), b.str());
    }
  }

  /// @brief Reads a string setting of at most `limit` bytes; refuses it unless it equals `own`.
  void same_string(std::string_view what, std::string_view own, std::size_t limit) {
    const std::string v = string(what, limit);
    if (v != own) {
      mismatch(what, "'" + v + "'", "'" + std::string(own) + "'");
    }
  }

  /// @brief Throws CheckpointError: `what` is `in_file` in the checkpoint, `own` in the object
  /// it is loaded into.
  [[noreturn]] void mismatch(std::string_view what,
                             const std::string& in_file,
                             const std::string& own) const {
    fail(std::string(what) + " is " + in_file + " in the checkpoint but " + own +
         " in the agent it is loaded into");
  }

  /// @brief Bytes not read yet.
  [[nodiscard]] std::size_t remaining() const { return data_.size() - pos_; }

  /// @brief Bytes read so far.
  [[nodiscard]] std::size_t position() const { return pos_; }

  /// @brief The checkpoint format version the bytes were written in, as the checkpoint's header
  /// says (load_checkpoint_bytes() sets it), so that a component can read the layout of an
  /// older version; 0 when nothing set it: the newest layout.
  [[nodiscard]] std::uint32_t format_version() const { return format_version_; }

  /// @brief See format_version().
  void set_format_version(std::uint32_t version) { format_version_ = version; }

  /// @brief Throws CheckpointError with the context and `message`.
  [[noreturn]] void fail(const std::string& message) const {
    throw CheckpointError(context_ + ": " + message);
  }

 private:
  void need(std::string_view what, std::size_t n, std::size_t item) const {
    if (item > 0 && n > remaining() / item) {
      fail(std::string(what) + ": needs " + std::to_string(n) + " x " + std::to_string(item) +
           " bytes at offset " + std::to_string(pos_) + ", only " + std::to_string(remaining()) +
           " are left (truncated)");
    }
  }

  template <class T>
  T raw(std::string_view what) {
    need(what, 1, sizeof(T));
    T v;
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }

  std::span<const std::uint8_t> data_;
  std::size_t pos_ = 0;
  std::string context_;
  std::uint32_t format_version_ = 0;
};

/// @brief Writes a generator's state: the 312 state words and the position of
/// std::mt19937_64 (taken from its standard stream form), 313 x 8 bytes.
inline void write_rng(BinaryWriter& w, const Rng& rng) {
  std::ostringstream os;
  os << rng;
  std::istringstream is(os.str());
  for (std::size_t i = 0; i < kRngStateWords; ++i) {
    std::uint64_t x = 0;
    is >> x;
    w.u64(x);
  }
}

/// @brief Reads a generator state written by write_rng(); refuses a position past the state.
inline Rng read_rng(BinaryReader& r, std::string_view what) {
  const auto words = r.bytes(what, kRngStateWords * 8);
  std::string text(kRngStateWords * 21, ' ');
  char* out = text.data();
  std::uint64_t x = 0;
  for (std::size_t i = 0; i < kRngStateWords; ++i) {
    std::memcpy(&x, words.data() + i * 8, 8);
    out = std::to_chars(out, text.data() + text.size(), x).ptr + 1;  // then a space
  }
  if (x > kRngStateWords - 1) {
    r.fail(std::string(what) + " has position " + std::to_string(x) + ", expected 0 to " +
           std::to_string(kRngStateWords - 1));
  }
  text.resize(static_cast<std::size_t>(out - text.data()));
  std::istringstream is(text);
  Rng rng;
  is >> rng;
  if (is.fail()) {
    r.fail(std::string(what) + " is not a std::mt19937_64 state");
  }
  return rng;
}

/// @brief Writes the features of `s` (no size: the reader knows it).
inline void write_state(BinaryWriter& w, const State& s) {
  w.f64s(std::span<const double>(s.data(), static_cast<std::size_t>(s.size())));
}

/// @brief Reads a state of `features` finite features.
inline State read_state(BinaryReader& r, int features, std::string_view what) {
  State s(features);
  for (int i = 0; i < features; ++i) {
    s[i] = r.finite(what);
  }
  return s;
}

/// @brief Writes a ChangeSet of states of `features` features.
inline void write_changes(BinaryWriter& w, const ChangeSet& c) {
  w.boolean(c.all);
  w.size(c.regions.size());
  for (const Region& reg : c.regions) {
    write_state(w, reg.lo);
    write_state(w, reg.hi);
  }
}

/// @brief Reads a ChangeSet written by write_changes() of at most `limit` regions.
inline ChangeSet read_changes(BinaryReader& r, int features, std::size_t limit) {
  ChangeSet c;
  c.all = r.boolean("change set 'all'");
  const std::size_t n =
      r.count("change regions", limit, 2 * static_cast<std::size_t>(features) * sizeof(double));
  c.regions.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    Region reg;
    reg.lo = read_state(r, features, "change region");
    reg.hi = read_state(r, features, "change region");
    c.regions.push_back(std::move(reg));
  }
  return c;
}

/// @brief The whole content of file `path`, refused (CheckpointError naming the file and its
/// size) if it is larger than `max_bytes`; std::runtime_error naming the file and strerror if it
/// cannot be read.
[[nodiscard]] inline std::vector<std::uint8_t> read_file(const std::filesystem::path& path,
                                                         std::uint64_t max_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);  // NOLINT: POSIX vararg
  if (fd < 0) {
    throw std::runtime_error("cannot open '" + path.string() + "': " + detail::os_reason(errno));
  }
  std::vector<std::uint8_t> out;
  std::uint8_t buf[1 << 16];
  for (;;) {
    const ::ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) {
        continue;
      }
      const int err = errno;
      ::close(fd);
      throw std::runtime_error("cannot read '" + path.string() + "': " + detail::os_reason(err));
    }
    if (n == 0) {
      break;
    }
    if (out.size() + static_cast<std::size_t>(n) > max_bytes) {
      ::close(fd);
      throw CheckpointError("'" + path.string() + "' is larger than the limit of " +
                            std::to_string(max_bytes) + " bytes");
    }
    out.insert(out.end(), buf, buf + n);
  }
  ::close(fd);
  return out;
}

/// @brief Writes `data` to `path` atomically: a kill or power cut at any moment leaves either
/// the old file or the new one, whole.
///
/// Writes a temporary file in the target's directory ("<name>.tmp.<pid>"), fsyncs it, renames
/// it over `path` and fsyncs the directory. On error the temporary file is removed and a
/// std::runtime_error names the file and strerror; `path` is then untouched.
inline void atomic_write_file(const std::filesystem::path& path,
                              std::span<const std::uint8_t> data) {
  namespace fs = std::filesystem;
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const fs::path tmp =
      dir / (path.filename().string() + ".tmp." + std::to_string(static_cast<long>(::getpid())));
  auto fail = [&](const std::string& what, const fs::path& file, int err) {
    ::unlink(tmp.c_str());
    throw std::runtime_error("cannot " + what + " '" + file.string() +
                             "': " + detail::os_reason(err));
  };
  const int fd =
      ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);  // NOLINT: vararg
  if (fd < 0) {
    throw std::runtime_error("cannot create '" + tmp.string() + "': " + detail::os_reason(errno));
  }
  std::size_t done = 0;
  while (done < data.size()) {
    const ::ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) {
        continue;
      }
      const int err = errno;
      ::close(fd);
      fail("write", tmp, err);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    fail("fsync", tmp, err);
  }
  if (::close(fd) != 0) {
    fail("close", tmp, errno);
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    fail("rename '" + tmp.string() + "' over", path, errno);
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);  // NOLINT: vararg
  if (dfd < 0) {
    throw std::runtime_error("cannot open directory '" + dir.string() +
                             "': " + detail::os_reason(errno));
  }
  const int rc = ::fsync(dfd);
  const int err = errno;
  ::close(dfd);
  if (rc != 0) {
    throw std::runtime_error("cannot fsync directory '" + dir.string() +
                             "': " + detail::os_reason(err));
  }
}

}  // namespace rtmba
