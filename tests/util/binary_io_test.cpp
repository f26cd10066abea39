// SPDX-License-Identifier: MIT
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/util/binary_io.hpp>

#include <unistd.h>

using namespace rtmba;
using Catch::Matchers::Contains;

namespace {

std::filesystem::path temp_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() /
             ("rtmba_binary_io_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace

TEST_CASE("binary_io: CRC-32 matches the IEEE check value", "[util][binary_io]") {
  const std::string s = "123456789";
  const std::vector<std::uint8_t> b(s.begin(), s.end());
  REQUIRE(crc32(b) == 0xCBF43926U);
  // Continuing from a partial checksum gives the checksum of the whole.
  const std::span<const std::uint8_t> all(b);
  REQUIRE(crc32(all.subspan(4), crc32(all.first(4))) == 0xCBF43926U);
  REQUIRE(crc32({}) == 0U);
}

TEST_CASE("binary_io: CRC-32 of longer inputs matches zlib's, from any split point",
          "[util][binary_io]") {
  // The checkpoint format's checksum is the standard CRC-32: the values are zlib.crc32's.
  std::vector<std::uint8_t> bytes(256);
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    bytes[i] = static_cast<std::uint8_t>(i);
  }
  const std::span<const std::uint8_t> all(bytes);
  REQUIRE(crc32(all) == 0x29058C73U);
  for (std::size_t split = 0; split <= all.size(); ++split) {
    CAPTURE(split);
    REQUIRE(crc32(all.subspan(split), crc32(all.first(split))) == 0x29058C73U);
  }
  std::vector<std::uint8_t> mib;
  mib.reserve(std::size_t{1} << 20U);
  for (int k = 0; k < 4096; ++k) {
    mib.insert(mib.end(), bytes.begin(), bytes.end());
  }
  REQUIRE(crc32(mib) == 0x04D0E435U);
}

TEST_CASE("binary_io: every value round-trips bit for bit", "[util][binary_io]") {
  BinaryWriter w;
  w.u8(7);
  w.boolean(true);
  w.u32(0xDEADBEEFU);
  w.u64(std::numeric_limits<std::uint64_t>::max());
  w.i32(-5);
  w.i64(std::numeric_limits<std::int64_t>::min());
  w.f64(-0.0);
  w.f64(std::numeric_limits<double>::quiet_NaN());
  w.string("forest");
  const std::vector<double> v{1.5, -2.25, 1e300};
  w.size(v.size());
  w.f64s(v);
  BinaryReader r(w.data());
  REQUIRE(r.u8("a") == 7);
  REQUIRE(r.boolean("b"));
  REQUIRE(r.u32("c") == 0xDEADBEEFU);
  REQUIRE(r.u64("d") == std::numeric_limits<std::uint64_t>::max());
  REQUIRE(r.i32("e") == -5);
  REQUIRE(r.i64("f") == std::numeric_limits<std::int64_t>::min());
  const double z = r.f64("g");
  REQUIRE(z == 0.0);
  REQUIRE(std::signbit(z));
  REQUIRE(std::isnan(r.f64("h")));
  REQUIRE(r.string("name", 100) == "forest");
  std::vector<double> back;
  r.f64s("values", r.count("count", 10, sizeof(double)), back);
  REQUIRE(back == v);
  REQUIRE_NOTHROW(r.expect_end("payload"));
}

TEST_CASE("binary_io: truncated input is refused at every length", "[util][binary_io]") {
  BinaryWriter w;
  w.u64(1);
  w.f64(2.0);
  w.string("abc");
  const auto& bytes = w.data();
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    BinaryReader r(std::span<const std::uint8_t>(bytes).first(n), "test");
    REQUIRE_THROWS_AS(
        [&] {
          (void)r.u64("x");
          (void)r.f64("y");
          (void)r.string("s", 10);
        }(),
        CheckpointError);
  }
}

TEST_CASE("binary_io: counts are checked against the limit and the bytes left",
          "[util][binary_io]") {
  BinaryWriter w;
  w.u64(1000);
  w.f64(1.0);
  {
    BinaryReader r(w.data(), "ckpt");
    REQUIRE_THROWS_WITH(r.count("experiences", 100, 8),
                        Contains("experiences is 1000") && Contains("limit of 100"));
  }
  {
    BinaryReader r(w.data(), "ckpt");
    REQUIRE_THROWS_WITH(r.count("experiences", 1U << 20U, 8),
                        Contains("experiences is 1000") && Contains("8 bytes are left"));
  }
  BinaryWriter huge;
  huge.u64(std::numeric_limits<std::uint64_t>::max());
  BinaryReader r(huge.data());
  REQUIRE_THROWS_AS(r.string("name", 64), CheckpointError);
  BinaryWriter flag;
  flag.u8(2);
  BinaryReader rf(flag.data());
  REQUIRE_THROWS_WITH(rf.boolean("terminal"), Contains("terminal is 2, expected 0 or 1"));
  BinaryWriter nan;
  nan.f64(std::numeric_limits<double>::infinity());
  BinaryReader rn(nan.data());
  REQUIRE_THROWS_WITH(rn.finite("reward"), Contains("reward is inf"));
}

TEST_CASE("binary_io: a generator state round-trips and garbage is refused", "[util][binary_io]") {
  Rng a = make_rng(3, 4);
  for (int i = 0; i < 1000; ++i) {
    (void)a();
  }
  BinaryWriter w;
  write_rng(w, a);
  BinaryReader r(w.data());
  Rng b = read_rng(r, "rng");
  for (int i = 0; i < 1000; ++i) {
    REQUIRE(a() == b());
  }
  REQUIRE(w.position() == kRngStateWords * 8);
  // A position past the 312 words is not a state; a truncated state is refused too.
  BinaryWriter bad;
  for (std::size_t i = 0; i + 1 < kRngStateWords; ++i) {
    bad.u64(i);
  }
  bad.u64(5000);
  BinaryReader rb(bad.data());
  REQUIRE_THROWS_AS(read_rng(rb, "rng"), CheckpointError);
  BinaryReader rt(std::span<const std::uint8_t>(w.data()).first(100));
  REQUIRE_THROWS_AS(read_rng(rt, "rng"), CheckpointError);
}

TEST_CASE("binary_io: atomic_write_file replaces the file whole and leaves no temporary",
          "[util][binary_io]") {
  const auto dir = temp_dir("atomic");
  const auto file = dir / "a.ckpt";
  const std::vector<std::uint8_t> one(100, 1);
  const std::vector<std::uint8_t> two(50, 2);
  atomic_write_file(file, one);
  REQUIRE(read_file(file, 1000) == one);
  atomic_write_file(file, two);
  REQUIRE(read_file(file, 1000) == two);
  REQUIRE(std::distance(std::filesystem::directory_iterator(dir),
                        std::filesystem::directory_iterator{}) == 1);
  REQUIRE_THROWS_WITH(read_file(file, 10), Contains("a.ckpt") && Contains("limit of 10"));
  REQUIRE_THROWS_WITH(read_file(dir / "missing", 10),
                      Contains("missing") && Contains("No such file"));
  REQUIRE_THROWS_WITH(atomic_write_file(dir / "no" / "dir" / "x", one),
                      Contains("x.tmp.") && Contains("No such file"));
  std::filesystem::remove_all(dir);
}
