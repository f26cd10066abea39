// SPDX-License-Identifier: MIT
// A checkpoint written before an option existed (its field absent from the checkpoint's run
// identity, on the config line and in the agent's settings) resumes in a run that leaves the
// option at its default, and is refused when the run sets it.
#include <cstdint>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include <rtmba/agent/checkpoint.hpp>
#include <rtmba/util/binary_io.hpp>

#include "cli/cli_helpers.hpp"
#include "cli/run_checkpoint.hpp"

using rtmba::test::check_usage_error;
using rtmba::test::ScratchDir;

TEST_CASE("cli: a checkpoint from before an option resumes at the option's default", "[cli]") {
  ScratchDir dir("new_option");
  const std::string run =
      "run --agent texplore --planner uct --rollouts 5 --env mcar --deterministic --nstates 10 "
      "--episodes 1 --seed 2";
  REQUIRE(dir.run(run + " --save c.ckpt --out a.jsonl").exit_code == 0);
  // The checkpoint as a build without --instance-probability wrote it.
  const std::string path = (dir.path() / "c.ckpt").string();
  rtmba::cli::RunCheckpoint c =
      rtmba::cli::decode(rtmba::read_file(path, rtmba::kMaxCheckpointBytes), "test");
  REQUIRE(c.identity.contains("instance_probability"));
  REQUIRE(c.identity.at("settings").at("agent").contains("instance_probability"));
  c.identity.erase("instance_probability");
  c.identity["settings"]["agent"].erase("instance_probability");
  const std::vector<std::uint8_t> older = rtmba::cli::encode(c);
  rtmba::atomic_write_file((dir.path() / "old.ckpt").string(), older);
  CHECK(dir.run(run + " --load old.ckpt --out b.jsonl").exit_code == 0);
  check_usage_error(dir, run + " --instance-probability 0.9 --load old.ckpt --out d.jsonl",
                    "instance_probability is absent in the checkpoint but 0.9 in this run");
  // Another field that the checkpoint has is still compared.
  check_usage_error(dir, run + " --lambda 0.5 --load old.ckpt --out e.jsonl",
                    "lambda is 0.1 in the checkpoint but 0.5 in this run");
}
