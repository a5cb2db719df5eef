/* forecast_csv.cpp's C twin, through the C API (convmotion.h):
 *
 *   forecast_csv_c <model.safetensors> <seed.csv> [horizon] [every]
 *
 * Prints the model and the recognized action on stderr, the forecast as CSV on stdout. */
#define _POSIX_C_SOURCE 200809L

#include <convmotion/convmotion.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Reads rows of exactly `cols` comma-separated numbers into a malloc'd array (*rows set);
 * returns NULL with a message on stderr on any error. */
static float* read_csv(const char* path, int cols, int* rows) {
  FILE* f = fopen(path, "r");
  if (f == NULL) {
    fprintf(stderr, "forecast_csv_c: %s: cannot open\n", path);
    return NULL;
  }
  size_t capacity = 0;
  float* values = NULL;
  char* line = NULL;
  size_t line_capacity = 0;
  int number = 0, ok = 1;
  *rows = 0;
  while (ok && getline(&line, &line_capacity, f) >= 0) {
    ++number;
    if (line[0] == '\n' || line[0] == '\r' || line[0] == '\0') continue;
    if ((size_t)(*rows + 1) * cols > capacity) {
      capacity = capacity ? 2 * capacity : (size_t)64 * cols;
      float* grown = realloc(values, capacity * sizeof(float));
      if (grown == NULL) {
        fprintf(stderr, "forecast_csv_c: out of memory\n");
        ok = 0;
        break;
      }
      values = grown;
    }
    const char* p = line;
    for (int c = 0; c < cols && ok; ++c) {
      char* end = NULL;
      float v = strtof(p, &end);
      const char want = c + 1 < cols ? ',' : '\n';
      if (end == p || !isfinite(v) || !(*end == want || (want == '\n' && (*end == '\r' || *end == '\0')))) {
        fprintf(stderr, "forecast_csv_c: %s:%d: value %d: expected %d comma-separated finite numbers\n", path, number,
                c + 1, cols);
        ok = 0;
      }
      values[(size_t)*rows * cols + c] = v;
      p = end + 1;
    }
    ++*rows;
  }
  free(line);
  fclose(f);
  if (!ok) {
    free(values);
    return NULL;
  }
  return values;
}

int main(int argc, char** argv) {
  if (argc < 3 || argc > 5) {
    fprintf(stderr, "usage: %s <model.safetensors> <seed.csv> [horizon=25] [every=1]\n", argv[0]);
    return 2;
  }
  const int horizon = argc > 3 ? atoi(argv[3]) : 25;
  const int every = argc > 4 ? atoi(argv[4]) : 1;
  if (horizon < 1 || every < 1) {
    fprintf(stderr, "forecast_csv_c: horizon and every must be positive integers\n");
    return 2;
  }

  int status = 1;
  convmotion_model* model = NULL;
  convmotion_forecaster* forecaster = NULL;
  float *rows = NULL, *seed = NULL, *out = NULL;
  if (convmotion_model_load(argv[1], &model) != CONVMOTION_OK) {
    fprintf(stderr, "forecast_csv_c: %s\n", convmotion_last_error());
    goto done;
  }
  const int raw = convmotion_model_raw_dim(model), seed_length = convmotion_model_seed_length(model);
  fprintf(stderr, "model %s (convmotion %s): dataset %s, raw_dim %d, seed %d frames at %d ms\n", argv[1],
          convmotion_version(), convmotion_model_dataset(model), raw, seed_length, convmotion_model_frame_ms(model));

  int n = 0;
  rows = read_csv(argv[2], raw, &n);
  if (rows == NULL) goto done;
  const int kept = (n + every - 1) / every;
  if (kept < seed_length) {
    fprintf(stderr, "forecast_csv_c: %s: %d frames, the model needs %d\n", argv[2], kept, seed_length);
    goto done;
  }
  const size_t seed_len = (size_t)seed_length * raw, out_len = (size_t)horizon * raw;
  seed = malloc(seed_len * sizeof(float));
  out = malloc(out_len * sizeof(float));
  if (seed == NULL || out == NULL) goto done;
  for (int k = 0; k < seed_length; ++k)
    memcpy(seed + (size_t)k * raw, rows + (size_t)(kept - seed_length + k) * every * raw, raw * sizeof(float));

  if (convmotion_forecaster_create(model, 1, 1, &forecaster) != CONVMOTION_OK ||
      convmotion_forecaster_forecast(forecaster, seed, seed_len, 1, horizon, out, out_len) != CONVMOTION_OK) {
    fprintf(stderr, "forecast_csv_c: %s\n", convmotion_last_error());
    goto done;
  }
  const int classes = convmotion_model_num_classes(model);
  if (classes > 0) {
    float* p = malloc((size_t)classes * sizeof(float));
    if (p != NULL &&
        convmotion_forecaster_classify(forecaster, seed, seed_len, 1, p, (size_t)classes) == CONVMOTION_OK) {
      int best = 0;
      for (int k = 1; k < classes; ++k)
        if (p[k] > p[best]) best = k;
      fprintf(stderr, "recognized action: %s (p = %.2f)\n", convmotion_model_class_name(model, best), p[best]);
    }
    free(p);
  }
  for (int t = 0; t < horizon; ++t)
    for (int d = 0; d < raw; ++d) printf("%.9g%c", out[(size_t)t * raw + d], d + 1 < raw ? ',' : '\n');
  status = 0;

done:
  free(out);
  free(seed);
  free(rows);
  convmotion_forecaster_free(forecaster);
  convmotion_model_free(model);
  return status;
}
