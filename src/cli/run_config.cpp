// SPDX-License-Identifier: MIT
#include "cli/run_config.hpp"

#include <algorithm>
#include <cmath>

#include "cli/text.hpp"

namespace rtmba::cli {
namespace {

template <class T>
void check_range(T x, const OptionRange& r, const std::string& option) {
  const auto d = static_cast<double>(x);
  switch (r.kind) {
    case OptionRange::Kind::kAny:
      return;
    case OptionRange::Kind::kAtLeast:
      if (!(d >= r.lo)) {
        throw UsageError(option + " is " + str(x) + ", expected at least " + str(r.lo));
      }
      return;
    case OptionRange::Kind::kClosed:
    case OptionRange::Kind::kOpenLow: {
      const bool open = r.kind == OptionRange::Kind::kOpenLow;
      if (!(open ? d > r.lo : d >= r.lo) || !(d <= r.hi)) {
        throw UsageError(option + " is " + str(x) + ", expected a value in " + (open ? "(" : "[") +
                         str(r.lo) + ", " + str(r.hi) + "]");
      }
      return;
    }
    case OptionRange::Kind::kFinite:
      if (!std::isfinite(d)) {
        throw UsageError(option + " is " + str(x) + ", expected a finite number");
      }
      return;
    case OptionRange::Kind::kPositiveFinite:
      if (!(std::isfinite(d) && d > 0.0)) {
        throw UsageError(option + " is " + str(x) + ", expected a positive finite number");
      }
      return;
  }
}

}  // namespace

const OptionValue& RunConfig::value(const std::string& option) const {
  const auto it = values.find(option);
  if (it == values.end()) {
    throw std::logic_error("rtmba run: no entry of the registry declares " + option);
  }
  return it->second;
}

RunConfig default_config(const std::vector<OptionSpec>& specs) {
  RunConfig cfg;
  for (const OptionSpec& s : specs) {
    OptionValue v;
    v.integer = s.default_integer;
    v.real = s.default_real;
    v.text = s.default_text;
    cfg.values[s.name] = v;
  }
  return cfg;
}

void check_value(const RunConfig& cfg, const OptionSpec& spec) {
  if (!cfg.has(spec.name)) {
    return;  // defaults are in range
  }
  const OptionValue& v = cfg.value(spec.name);
  switch (spec.kind) {
    case OptionKind::kFlag:
      return;
    case OptionKind::kInt:
      check_range(v.integer, spec.range, spec.name);
      if (v.integer > std::numeric_limits<int>::max() ||
          v.integer < std::numeric_limits<int>::min()) {
        throw UsageError(spec.name + " is " + str(v.integer) + ", expected at most " +
                         str(std::numeric_limits<int>::max()));
      }
      return;
    case OptionKind::kInt64:
      check_range(v.integer, spec.range, spec.name);
      return;
    case OptionKind::kReal:
      check_range(v.real, spec.range, spec.name);
      return;
    case OptionKind::kText:
      if (!spec.choices.empty() &&
          std::find(spec.choices.begin(), spec.choices.end(), v.text) == spec.choices.end()) {
        throw UsageError(spec.name + " is '" + v.text + "', expected one of " + join(spec.choices));
      }
      return;
  }
}

void check_experiment(const RunConfig& cfg) {
  check_range(cfg.episodes, {OptionRange::Kind::kAtLeast, 1, 0}, "--episodes");
  check_range(cfg.trials, {OptionRange::Kind::kAtLeast, 1, 0}, "--trials");
  check_range(cfg.seed, {OptionRange::Kind::kAtLeast, 0, 0}, "--seed");
  if (cfg.out.empty()) {
    throw UsageError("--out is empty, expected a file name or - for stdout");
  }
  if (!cfg.trace.empty() && (cfg.trace == cfg.out || cfg.trace == "-")) {
    throw UsageError("--trace is '" + cfg.trace + "', expected a file other than --out (" +
                     cfg.out + ") and other than stdout");
  }
}

}  // namespace rtmba::cli
