// SPDX-License-Identifier: MIT
#include "cli/run_config.hpp"

#include <algorithm>
#include <charconv>
#include <cstddef>
#include <system_error>
#include <type_traits>
#include <variant>

#include "cli/text.hpp"

namespace rtmba::cli {
namespace {

// Whether `text` is a decimal integer: an optional minus and digits only.
bool decimal_integer(const std::string& text) {
  const std::size_t digits = (!text.empty() && text[0] == '-') ? 1 : 0;
  return text.size() > digits &&
         std::all_of(text.begin() + static_cast<std::ptrdiff_t>(digits), text.end(),
                     [](char c) { return c >= '0' && c <= '9'; });
}

// Parses all of `text` as a T with std::from_chars (decimal, no prefix, no spaces).
template <class T>
T parse_strict(const std::string& option,
               const std::string& text,
               const Limit<T>& limit,
               const char* kind) {
  T x{};
  const char* first = text.data();
  const char* last = first + text.size();
  const auto [ptr, ec] = std::from_chars(first, last, x);
  if (ec == std::errc{} && ptr == last) {
    return x;
  }
  const bool out_of_range = std::is_integral_v<T>
                                ? decimal_integer(text)
                                : (ec == std::errc::result_out_of_range && ptr == last);
  if (out_of_range) {
    throw UsageError(option + " is " + text + ", expected a value in " + describe(limit));
  }
  throw UsageError(option + " is '" + text + "', expected " + kind + " in " + describe(limit));
}

}  // namespace

std::string describe_limit(const OptionLimit& limit) {
  return std::visit(
      [](const auto& l) -> std::string {
        if constexpr (std::is_same_v<std::decay_t<decltype(l)>, std::monostate>) {
          return "";
        } else {
          return describe(l);
        }
      },
      limit);
}

std::int64_t parse_integer(const std::string& option,
                           const std::string& text,
                           const Limit<std::int64_t>& limit) {
  return parse_strict(option, text, limit, "a decimal integer");
}

std::uint64_t parse_unsigned(const std::string& option,
                             const std::string& text,
                             const Limit<std::uint64_t>& limit) {
  return parse_strict(option, text, limit, "a decimal integer");
}

double parse_real(const std::string& option, const std::string& text, const Limit<double>& limit) {
  return parse_strict(option, text, limit, "a decimal number");
}

void parse_option(const OptionSpec& spec, const std::string& text, OptionValue& value) {
  switch (spec.kind) {
    case OptionKind::kInt:
    case OptionKind::kInt64:
      value.integers.clear();
      if (spec.list && text.find(',') != std::string::npos) {
        std::size_t start = 0;
        for (;;) {
          const std::size_t comma = text.find(',', start);
          const auto& limit = std::get<Limit<std::int64_t>>(spec.limit);
          value.integers.push_back(
              parse_integer(spec.name, text.substr(start, comma - start), limit));
          // Each value of the list within the limit (check_value checks only the first).
          check_limit(spec.name, value.integers.back(), limit);
          if (comma == std::string::npos) {
            break;
          }
          start = comma + 1;
        }
        value.integer = value.integers.front();
        return;
      }
      value.integer = parse_integer(spec.name, text, std::get<Limit<std::int64_t>>(spec.limit));
      return;
    case OptionKind::kReal:
      value.real = parse_real(spec.name, text, std::get<Limit<double>>(spec.limit));
      return;
    case OptionKind::kFlag:
    case OptionKind::kText:
      break;
  }
  throw std::logic_error("rtmba run: " + spec.name + " is not a number");
}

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
    v.kind = s.kind;
    v.optional = s.optional;
    cfg.values[s.name] = v;
  }
  return cfg;
}

void check_value(const RunConfig& cfg, const OptionSpec& spec, const OptionLimit& narrower) {
  if (!cfg.has(spec.name)) {
    return;  // defaults are in range (Registry::add_options checks)
  }
  const OptionValue& v = cfg.value(spec.name);
  const OptionLimit& limit =
      std::holds_alternative<std::monostate>(narrower) ? spec.limit : narrower;
  switch (spec.kind) {
    case OptionKind::kFlag:
      return;
    case OptionKind::kInt:
    case OptionKind::kInt64:
      check_limit(spec.name, v.integer, std::get<Limit<std::int64_t>>(limit));
      return;
    case OptionKind::kReal:
      check_limit(spec.name, v.real, std::get<Limit<double>>(limit));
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
  check_limit<std::int64_t>("--episodes", cfg.episodes, limits::kRunEpisodes);
  check_limit<std::int64_t>("--trials", cfg.trials, limits::kTrials);
  if (cfg.out.empty()) {
    throw UsageError("--out is empty, expected a file name or - for stdout");
  }
  if (!cfg.trace.empty() && (cfg.trace == cfg.out || cfg.trace == "-")) {
    throw UsageError("--trace is '" + cfg.trace + "', expected a file other than --out (" +
                     cfg.out + ") and other than stdout");
  }
  if (cfg.checkpoint_every != 0 && cfg.save.empty()) {
    throw UsageError("--checkpoint-every " + std::to_string(cfg.checkpoint_every) +
                     " needs --save FILE, the checkpoint it overwrites");
  }
  if (cfg.checkpoint_every != 0) {
    check_limit<std::int64_t>("--checkpoint-every", cfg.checkpoint_every, limits::kCheckpointEvery);
  }
  if ((!cfg.save.empty() || !cfg.load.empty()) && cfg.trials != 1) {
    throw UsageError(std::string(cfg.save.empty() ? "--load" : "--save") +
                     " checkpoints a run of one trial, got --trials " + std::to_string(cfg.trials) +
                     ", expected --trials 1");
  }
  if (cfg.save == "-") {
    throw UsageError("--save is '-', expected a file name (a checkpoint is not written to stdout)");
  }
}

}  // namespace rtmba::cli
