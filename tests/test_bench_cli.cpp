// motionpred bench: the JSON line's keys and their consistency, --input seeds, streaming
// mode and its errors. Timings themselves are not asserted (CI machines are shared).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "io/csv.hpp"
#include "testing.hpp"

namespace convmotion::testing {
namespace {

const std::string kModel = std::string(CONVMOTION_FIXTURES_DIR) + "/valid_d45.safetensors";

nlohmann::json run_json(const std::string& args) {
  const CommandResult r = run_command(motionpred_path() + " bench -m " + kModel + " --json " + args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.find('\n'), r.out.size() - 1) << "not one line: " << r.out;
  return nlohmann::json::parse(r.out);
}

TEST(BenchCli, ForecastJsonIsConsistent) {
  const nlohmann::json j = run_json("--batch 3 --threads 1 --horizon 7 --iterations 12 --warmup 2 --samples");
  EXPECT_EQ(j["mode"], "forecast");
  EXPECT_EQ(j["batch"], 3);
  EXPECT_EQ(j["threads"], 1);
  EXPECT_EQ(j["horizon"], 7);
  EXPECT_EQ(j["iterations"], 12);
  const double median = j["latency_ms_median"], p99 = j["latency_ms_p99"];
  EXPECT_GT(median, 0.0);
  EXPECT_GE(p99, median);
  EXPECT_GE(median, j["latency_ms_min"].get<double>());
  EXPECT_LE(p99, j["latency_ms_max"].get<double>());
  EXPECT_DOUBLE_EQ(j["ms_per_sequence"].get<double>(), median / 3);
  ASSERT_EQ(j["samples_ms"].size(), 12u);
  // The engine's own count of the work done: positive, never more than the naive count.
  const double executed = j["executed_flops_per_call"], naive = j["naive_flops_per_call"];
  EXPECT_GT(executed, 0.0);
  EXPECT_LE(executed, naive);
  EXPECT_NEAR(j["gflops_executed"].get<double>(), executed / (median * 1e6), 1e-9 * executed / (median * 1e6));
  // gflops = naive FLOPs of one call / median seconds
  EXPECT_NEAR(j["gflops_naive_equivalent"].get<double>(), j["naive_flops_per_call"].get<double>() / (median * 1e6),
              1e-9 * j["gflops_naive_equivalent"].get<double>());
}

TEST(BenchCli, StreamingJson) {
  const nlohmann::json j = run_json("--streaming --iterations 30 --warmup 1");
  EXPECT_EQ(j["mode"], "streaming");
  EXPECT_EQ(j["batch"], 1);
  EXPECT_EQ(j["iterations"], 30);
  EXPECT_GT(j["latency_ms_median"].get<double>(), 0.0);
  EXPECT_FALSE(j.contains("samples_ms"));
  EXPECT_FALSE(j.contains("gflops_executed"));  // StreamingForecaster does not count its work
}

TEST(BenchCli, SeedsFromInputFile) {
  TempDir dir;
  // 55 frames: batch 8 takes the 6 windows that fit, then wraps around.
  const std::vector<float> rows = random_floats(55 * 51, 3, -0.5f, 0.5f);
  write_text(dir.path("seed.csv"), format_pose_csv(rows.data(), 55, 51));
  const nlohmann::json j = run_json("--batch 8 --iterations 3 --input " + dir.path("seed.csv"));
  EXPECT_EQ(j["seeds"], dir.path("seed.csv"));
  const nlohmann::json s = run_json("--streaming --iterations 80 --input " + dir.path("seed.csv"));
  EXPECT_EQ(s["iterations"], 80);
}

TEST(BenchCli, ErrorsAreOneLineAndNameTheProblem) {
  TempDir dir;
  const std::vector<float> rows = random_floats(10 * 51, 3);
  write_text(dir.path("short.csv"), format_pose_csv(rows.data(), 10, 51));
  const std::string bench = motionpred_path() + " bench -m " + kModel;

  CommandResult r = run_command(bench + " --input " + dir.path("short.csv"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("short.csv: 10 frames, the model needs a seed of 50"), std::string::npos) << r.err;

  r = run_command(bench + " --streaming --batch 4");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--batch must be 1"), std::string::npos) << r.err;

  r = run_command(motionpred_path() + " bench -m " + dir.path("missing.safetensors"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("missing.safetensors"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  EXPECT_TRUE(r.out.empty());

  r = run_command(bench + " --batch 0");
  EXPECT_EQ(r.exit_code, 2);

  for (const char* nan : {"nan", "NaN", "-nan"}) {  // CLI11's Range alone lets NaN through
    r = run_command(bench + " -t 1 --min-time " + nan);
    EXPECT_EQ(r.exit_code, 2) << nan << ": " << r.err;
    EXPECT_NE(r.err.find(std::string("--min-time: must be a finite number, got ") + nan), std::string::npos) << r.err;
  }

  // The output buffer is bounded before it is allocated (this one would be 13 TiB).
  r = run_command(bench + " -t 1 -n 1 -w 0 --batch 65536 --horizon 1048576");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--batch 65536 x --horizon 1048576 x raw_dim 51 would need"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("MiB of forecast output, over 2048 MiB"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
}

// A table that could not be written (a full disk, here /dev/full) is a failure, not exit 0.
TEST(BenchCli, AFailedWriteToStdoutFailsTheCommand) {
  for (const std::string& cmd :
       {" bench -m " + kModel + " -t 1 -n 2 -w 0", " info -m " + kModel, " info --json -m " + kModel}) {
    // run_command sends stdout to its own file; the group's redirection wins inside it.
    const CommandResult r = run_command("{ " + motionpred_path() + cmd + " > /dev/full; }");
    EXPECT_EQ(r.exit_code, 1) << cmd;
    EXPECT_EQ(r.err, "motionpred: stdout: write failed\n") << cmd;
  }
}

}  // namespace
}  // namespace convmotion::testing
