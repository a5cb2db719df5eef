#!/usr/bin/env bash
# Quick start: installs what is missing, builds motionpred, and forecasts one second of the
# bundled CMU walking sequence with the shipped model, printing the recognized action and
# the error against what really happened. Usage: scripts/quickstart.sh [build-dir]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
model=weights/cmu.safetensors
sample=data/samples/walking_1.txt   # CMU test sequence walking_1 (117 numbers a frame)

bash scripts/install-deps.sh
# The same configuration as scripts/test.sh, so that running it next rebuilds nothing.
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCONVMOTION_WERROR=ON -DCONVMOTION_BUILD_TESTS=ON \
  -DCONVMOTION_BUILD_BENCH=ON >/dev/null
cmake --build "$build" -j "$(nproc)" --target motionpred

if [ ! -f "$model" ]; then
  echo "quickstart: $model is missing (see weights/README.md)" >&2
  exit 1
fi
mkdir -p out
echo
echo "== the model"
"$build"/motionpred info -m "$model" | head -8
echo
echo "== forecast: 1000 ms (25 frames) after frames 100..149 of $sample (every second row)"
"$build"/motionpred predict -m "$model" -i "$sample" --every 2 --start 100 --continuation -o out/walking_1.forecast.csv
echo "wrote out/walking_1.forecast.csv: $(wc -l < out/walking_1.forecast.csv) frames of $(head -1 out/walking_1.forecast.csv | tr ',' '\n' | wc -l) numbers"
echo
echo "== picture: seed, forecast and truth"
"$build"/motionpred render -m "$model" -i "$sample" --every 2 --start 100 --continuation -o out/walking_1.png
echo "wrote out/walking_1.png"
