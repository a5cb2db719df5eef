// One immutable Model shared by many threads, each with its own Forecaster: concurrent
// forecasts give exactly the single-threaded results. scripts/sanitize.sh runs this under
// ThreadSanitizer (with OPENBLAS_NUM_THREADS=1: Debian's OpenBLAS is not TSan-instrumented).
#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <thread>

#include "convmotion/convmotion.hpp"
#include "io/safetensors.hpp"

namespace convmotion {
namespace {

constexpr int kThreads = 8;

struct Cases {
  std::shared_ptr<const Model> model;
  std::vector<float> seeds;  // cases x seed_length x raw_dim
  int cases = 0;
  size_t seed_floats() const { return static_cast<size_t>(model->config().seed_length) * model->config().raw_dim; }
  const float* seed(int c) const { return seeds.data() + c * seed_floats(); }
};

Cases load(const std::string& name) {
  const std::string dir = CONVMOTION_FIXTURES_DIR;
  Cases c;
  c.model = Model::load(dir + "/" + name + ".safetensors");
  const SafetensorsFile f = SafetensorsFile::read(dir + "/" + name + ".cases.safetensors");
  c.seeds = f.f32("seeds");
  c.cases = static_cast<int>(f.entry("seeds").shape[0]);
  return c;
}

// Bitwise equality, so that -0 vs 0 or two different NaNs would count as a difference.
bool same_bits(const std::vector<float>& a, const float* b) {
  return std::memcmp(a.data(), b, a.size() * sizeof(float)) == 0;
}

class Threads : public ::testing::TestWithParam<const char*> {};

TEST_P(Threads, EightThreadsShareOneModelAndMatchSingleThreadedResults) {
  const Cases c = load(GetParam());
  const Config& cfg = c.model->config();
  constexpr int kHorizon = 25, kIterations = 12;
  const size_t out_floats = static_cast<size_t>(kHorizon) * cfg.raw_dim;

  // Single-threaded reference: one sequence at a time on one thread.
  std::vector<std::vector<float>> want(c.cases, std::vector<float>(out_floats));
  {
    Forecaster one(c.model, 1, 1);
    for (int k = 0; k < c.cases; ++k) one.forecast(c.seed(k), 1, kHorizon, want[k].data());
  }

  std::atomic<int> mismatches{0}, forecasts{0};
  std::atomic<bool> go{false};
  std::vector<std::string> errors(kThreads);
  std::vector<std::thread> pool;
  for (int t = 0; t < kThreads; ++t) {
    // A copy of the shared_ptr per thread: the model is shared, the forecasters are not.
    pool.emplace_back([&, t, model = c.model] {
      try {
        while (!go.load()) std::this_thread::yield();
        // Thread 0..3: a long-lived forecaster, batch 1, one thread.
        // Thread 4..5: a long-lived forecaster over the whole batch with two worker threads.
        // Thread 6..7: a fresh forecaster per iteration (construction and teardown race too).
        Forecaster mine(model, t < 4 ? 1 : c.cases, t >= 4 && t < 6 ? 2 : 1);
        std::vector<float> out(out_floats * c.cases);
        for (int i = 0; i < kIterations; ++i) {
          if (t < 4 || t >= 6) {
            const int k = (t + i) % c.cases;
            if (t >= 6) {
              Forecaster fresh(model, 1, 1 + i % 2);
              fresh.forecast(c.seed(k), 1, kHorizon, out.data());
            } else {
              mine.forecast(c.seed(k), 1, kHorizon, out.data());
            }
            if (!same_bits(want[k], out.data())) ++mismatches;
          } else {
            mine.forecast(c.seeds.data(), c.cases, kHorizon, out.data());
            for (int k = 0; k < c.cases; ++k)
              if (!same_bits(want[k], out.data() + k * out_floats)) ++mismatches;
          }
          ++forecasts;
        }
      } catch (const std::exception& e) {
        errors[t] = e.what();
      }
    });
  }
  go = true;
  for (std::thread& th : pool) th.join();
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(errors[t], "") << "thread " << t;
  EXPECT_EQ(forecasts.load(), kThreads * kIterations);
  EXPECT_EQ(mismatches.load(), 0);
}

// Each thread streams the same frames into its own StreamingForecaster over the shared
// model; every tick's forecast equals the batch forecaster's over the same window.
TEST_P(Threads, StreamingForecastersShareOneModel) {
  const Cases c = load(GetParam());
  const Config& cfg = c.model->config();
  constexpr int kHorizon = 5, kExtra = 6;
  const int S = cfg.seed_length, raw = cfg.raw_dim;
  // A frame sequence longer than one seed: case 0's seed followed by case 1's first frames.
  std::vector<float> frames(c.seed(0), c.seed(0) + c.seed_floats());
  frames.insert(frames.end(), c.seed(1), c.seed(1) + static_cast<size_t>(kExtra) * raw);
  std::vector<std::vector<float>> want(kExtra + 1);
  {
    Forecaster one(c.model, 1, 1);
    for (int e = 0; e <= kExtra; ++e) {
      want[e].resize(static_cast<size_t>(kHorizon) * raw);
      one.forecast(frames.data() + static_cast<size_t>(e) * raw, 1, kHorizon, want[e].data());
    }
  }
  std::atomic<int> mismatches{0};
  std::vector<std::string> errors(kThreads);
  std::vector<std::thread> pool;
  for (int t = 0; t < kThreads; ++t)
    pool.emplace_back([&, t] {
      try {
        StreamingForecaster s(c.model);
        std::vector<float> out(static_cast<size_t>(kHorizon) * raw);
        for (int f = 0; f < S + kExtra; ++f) {
          s.push(frames.data() + static_cast<size_t>(f) * raw);
          if (!s.ready()) continue;
          s.forecast(kHorizon, out.data());
          if (!same_bits(want[f + 1 - S], out.data())) ++mismatches;
        }
      } catch (const std::exception& e) {
        errors[t] = e.what();
      }
    });
  for (std::thread& th : pool) th.join();
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(errors[t], "") << "thread " << t;
  EXPECT_EQ(mismatches.load(), 0);
}

INSTANTIATE_TEST_SUITE_P(Fixtures, Threads, ::testing::Values("valid_d45", "same_odd"));

// Loading is free of shared state too: eight concurrent loads of one file agree.
TEST(ThreadsLoad, ConcurrentLoadsOfOneFileAgree) {
  const std::string path = std::string(CONVMOTION_FIXTURES_DIR) + "/same_d24.safetensors";
  std::vector<std::shared_ptr<const Model>> models(kThreads);
  std::vector<std::thread> pool;
  for (int t = 0; t < kThreads; ++t) pool.emplace_back([&, t] { models[t] = Model::load(path); });
  for (std::thread& th : pool) th.join();
  const Cases c = load("same_d24");
  Forecaster ref(c.model, 1, 1);
  const std::vector<float> want = ref.forecast(std::vector<float>(c.seed(0), c.seed(0) + c.seed_floats()), 1, 4);
  for (int t = 0; t < kThreads; ++t) {
    ASSERT_TRUE(models[t]);
    EXPECT_EQ(models[t]->parameter_count(), c.model->parameter_count());
    Forecaster f(models[t], 1, 1);
    EXPECT_TRUE(same_bits(want, f.forecast(std::vector<float>(c.seed(0), c.seed(0) + c.seed_floats()), 1, 4).data()));
  }
}

}  // namespace
}  // namespace convmotion
