// SPDX-License-Identifier: MIT
#pragma once
// The `rtmba run` configuration: the experiment's own options (agent, environment, episodes,
// trials, seed, output) as fields, and every option an agent family or environment of the
// registry declares (registry.hpp) as a value looked up by its long name.

#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include <rtmba/defaults.hpp>
#include <rtmba/util/limits.hpp>

namespace rtmba::cli {

/// Bad command-line input: the command prints the message and exits with kExitUsage.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

inline constexpr int kExitUsage = 2;    ///< bad input: nothing was run or written
inline constexpr int kExitFailure = 1;  ///< the run failed after it started

inline constexpr int kDefaultEpisodes = 1000;  ///< the reference runner's --nepisodes default
inline constexpr int kDefaultTrials = 1;       ///< the reference runs one trial

/// What kind of value an option holds.
enum class OptionKind {
  kFlag,   ///< present or not
  kInt,    ///< an integer that fits an int
  kInt64,  ///< a 64-bit integer
  kReal,   ///< a double
  kText,   ///< a string
};

/// The accepted values of a numeric option, from the table of rtmba/util/limits.hpp: a
/// Limit<std::int64_t> for kInt and kInt64, a Limit<double> for kReal, none (monostate) for flags
/// and text. Registry::add_options refuses a numeric option without one.
using OptionLimit = std::variant<std::monostate, Limit<std::int64_t>, Limit<double>>;

/// "[0, 1)": the interval of a limit; empty for none.
std::string describe_limit(const OptionLimit& limit);

/// One option an entry of the registry declares: its names, kind, default, range and help.
struct OptionSpec {
  std::string name{};     ///< the long name, "--gamma"; values are looked up by it
  std::string aliases{};  ///< further CLI11 names, ",--discountfactor"; empty if none
  OptionKind kind = OptionKind::kFlag;
  std::string group{};    ///< the help section: "Environment", "Agent" or "Model-based"
  std::string help{};     ///< what it does and its range (the help prefixes who takes it)
  bool optional = false;  ///< no default: the value is unset unless given
  std::int64_t default_integer = 0;
  double default_real = 0.0;
  std::string default_text{};
  OptionLimit limit{};                 ///< the accepted values (every numeric option has one)
  std::vector<std::string> choices{};  ///< kText: the accepted values (empty: any)
  std::string excludes{};              ///< an option that may not be given with this one
  /// A knob only the car study needs: listed under "Study options" by `rtmba run --help-all`
  /// only (still accepted by run and Python).
  bool study = false;
  /// kInt: also accepts a comma-separated list of values, each within the limit ("10,20,8": one
  /// per feature for --nstates); OptionValue::integers holds a list of two or more.
  bool list = false;
};

/// The value of one option (the field its kind names is the live one).
struct OptionValue {
  bool flag = false;
  std::int64_t integer = 0;
  /// A list given to an OptionSpec::list option (two or more values; `integer` is the first);
  /// empty for a single value.
  std::vector<std::int64_t> integers;
  double real = 0.0;
  std::string text;
  OptionKind kind = OptionKind::kFlag;  ///< its OptionSpec's, so the value can be written
  bool optional = false;                ///< its OptionSpec's: unset unless given
};

/// Every option of `rtmba run`. `given` holds the long names of the options that were given on
/// the command line; `values` one entry per option of the registry, its default unless given.
struct RunConfig {
  std::string agent;  ///< a family of the registry
  std::string env;    ///< an environment of the registry
  int episodes = kDefaultEpisodes;
  int trials = kDefaultTrials;
  std::uint64_t seed = kDefaultExperimentSeed;  ///< any 64-bit value (limits::kSeed)
  std::string out = "-";                        ///< "-" = stdout
  std::string trace;                            ///< empty = no trace
  std::string clock;           ///< --clock lockstep|fixed|realtime; empty = the default
  double speedup = 1.0;        ///< --speedup: the world runs this many times faster than wall time
  bool speedup_given = false;  ///< whether --speedup was given
  std::string save;            ///< --save: the checkpoint file written at the end; empty = none
  int checkpoint_every = 0;    ///< --checkpoint-every: also every N episodes; 0 = only at the end
  std::string load;            ///< --load: the checkpoint the run resumes from; empty = none

  std::map<std::string, OptionValue> values;
  std::set<std::string> given;
  /// Options the caller set itself (given, or a flag set false in Python): a preset leaves them.
  std::set<std::string> explicit_options;
  /// --preset: as given (empty: none); apply_preset() replaces it by the preset it applied.
  std::string preset;
  /// The options the preset set (apply_preset), in its order.
  std::vector<std::string> preset_options;

  [[nodiscard]] bool has(const std::string& option) const { return given.count(option) > 0; }

  /// The value of a flag: true iff given.
  [[nodiscard]] bool flag(const std::string& option) const { return has(option); }

  [[nodiscard]] std::int64_t integer(const std::string& option) const {
    return value(option).integer;
  }

  [[nodiscard]] int int32(const std::string& option) const {
    return static_cast<int>(value(option).integer);
  }

  [[nodiscard]] double real(const std::string& option) const { return value(option).real; }

  [[nodiscard]] const std::string& text(const std::string& option) const {
    return value(option).text;
  }

  /// The integer of an optional option, or nothing if it was not given.
  [[nodiscard]] std::optional<std::int64_t> maybe_integer(const std::string& option) const {
    return has(option) ? std::optional<std::int64_t>(integer(option)) : std::nullopt;
  }

  /// @throws std::logic_error if no entry of the registry declares `option`.
  [[nodiscard]] const OptionValue& value(const std::string& option) const;
};

/// A configuration holding the default of every option in `specs`.
RunConfig default_config(const std::vector<OptionSpec>& specs);

/// Throws UsageError naming the value and the limit if a given value of `spec` is outside its
/// limit (or `narrower`, a tighter limit an entry sets, if not monostate) or not one of its
/// choices.
void check_value(const RunConfig& cfg, const OptionSpec& spec, const OptionLimit& narrower = {});

/// The number `text` of `option`, parsed strictly: decimal only (no hex, octal or binary
/// prefix), no sign on unsigned values, no leading or trailing space or other characters.
/// Checks nothing else: the range check is check_value's (or the caller's).
/// @throws UsageError naming the option, the text and `limit` if `text` is not such a number or
/// does not fit the type.
std::int64_t parse_integer(const std::string& option,
                           const std::string& text,
                           const Limit<std::int64_t>& limit);
/// As parse_integer, for an unsigned 64-bit value (--seed).
std::uint64_t parse_unsigned(const std::string& option,
                             const std::string& text,
                             const Limit<std::uint64_t>& limit);
/// As parse_integer, for a double: decimal or decimal exponent notation, or inf/nan (which every
/// limit refuses).
double parse_real(const std::string& option, const std::string& text, const Limit<double>& limit);

/// Parses `text` as the value of `spec` into `value` (kInt, kInt64, kReal; strict as
/// parse_integer).
void parse_option(const OptionSpec& spec, const std::string& text, OptionValue& value);

/// Throws UsageError naming the value and the limit unless `limit` contains `x`.
template <class T>
void check_limit(const std::string& option, T x, const Limit<T>& limit) {
  if (!limit.contains(x)) {
    throw UsageError(limit_message(option, x, limit));
  }
}

/// Throws UsageError on a bad experiment option (episodes, trials, seed, out, trace, save,
/// checkpoint-every, load).
void check_experiment(const RunConfig& cfg);

}  // namespace rtmba::cli
