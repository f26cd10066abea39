// SPDX-License-Identifier: MIT
// --explore, --v / --b, --n, --epsilon and --combo: refused where they do not apply, with the
// value and the limit (the runs: explore_option_slow_test.cpp).
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli_helpers.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::ScratchDir;

TEST_CASE("cli: --explore options are refused where they do not apply", "[cli]") {
  ScratchDir dir("explore_refused");
  const std::string mcar = "run --env mcar --episodes 1 ";
  check_usage_error(dir, mcar + "--agent texplore --explore sometimes", "--explore");
  check_usage_error(dir, mcar + "--agent texplore --v 1",
                    "--v applies only to --explore variancenovelty");
  check_usage_error(dir, mcar + "--agent texplore --explore greedy --n 1",
                    "--n applies only to --explore variancenovelty");
  check_usage_error(dir, mcar + "--agent texplore --explore variancenovelty --v -1", "--v is -1");
  check_usage_error(dir, mcar + "--agent texplore --explore variancenovelty --v 1 --b 1",
                    "--b is another name for --v");
  check_usage_error(dir, mcar + "--agent texplore --epsilon 0.2",
                    "--epsilon applies only to --explore epsilongreedy");
  check_usage_error(dir, mcar + "--agent texplore --explore epsilongreedy --epsilon 2",
                    "--epsilon is 2");
  check_usage_error(dir, mcar + "--agent rmax --explore greedy",
                    "--model tabular explores as R-Max does");
  check_usage_error(dir, mcar + "--agent rmax --combo best",
                    "--combo applies only to --model forest");
  check_usage_error(dir, mcar + "--agent qlearner --explore greedy", "--explore");
}
