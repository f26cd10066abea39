// SPDX-License-Identifier: MIT
#pragma once
// Small text helpers of the CLI's messages and help.

#include <sstream>
#include <string>
#include <vector>

namespace rtmba::cli {

/// `names` separated by `sep`: join({"a", "b"}, "|") is "a|b".
inline std::string join(const std::vector<std::string>& names, const std::string& sep = ", ") {
  std::string out;
  for (const std::string& n : names) {
    out += (out.empty() ? "" : sep) + n;
  }
  return out;
}

/// `names` as an English list: "a", "a or b", "a, b or c".
inline std::string join_or(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    out += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  }
  return out;
}

/// `x` as the stream prints it (0.3, 1e+06, -5).
template <class T>
std::string str(const T& x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

}  // namespace rtmba::cli
