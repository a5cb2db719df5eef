"""What the Python layer costs, and what releasing the GIL buys: figures printed, not asserted.

    python python/bench_python.py [--model weights/cmu.safetensors] [--motionpred build/motionpred]
                                  [--seconds 3] [--threads 1]

1. Batch 1, 25 frames: `motionpred bench --json` (the C++ loop) and then
   convmotion.Forecaster.forecast in a Python loop, same model, same thread count, same
   run; the median latency of each and their ratio (issue 25's target: Python at most 5 %
   above the C++ figure).
   Then the same on a tiny model, where the engine takes microseconds: the difference is
   the layer's own cost per call (conversion, checks, the call), a figure that noise on a
   shared machine moves far less than the ratio.
2. Two Python threads, each with its own single-threaded Forecaster, against the same work
   done by one thread: the speed-up (2.0 would be perfect on two free cores).
Shared machines are noisy: compare the figures of one run, not across runs.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import threading
import time

import numpy as np

import convmotion

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def python_latency(model, seed, threads: int, seconds: float) -> tuple[float, int]:
    f = convmotion.Forecaster(model, threads=threads)
    for _ in range(10):
        f.forecast(seed, 25)
    samples, t_end = [], time.perf_counter() + seconds
    while time.perf_counter() < t_end:
        t0 = time.perf_counter()
        f.forecast(seed, 25)
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples) * 1e3, len(samples)


def cpp_latency(mp: str, model_path: str, threads: int, seconds: float) -> tuple[float, int]:
    r = subprocess.run([mp, "bench", "-m", model_path, "-b", "1", "-t", str(threads), "-H", "25", "--min-time",
                        str(seconds), "--json"], check=True, capture_output=True, text=True)
    j = json.loads(r.stdout.strip().splitlines()[-1])
    return float(j["latency_ms_median"]), int(j["iterations"])


def threads_speedup(model, seed, calls: int) -> tuple[float, float]:
    def work(n):
        f = convmotion.Forecaster(model, threads=1)
        for _ in range(n):
            f.forecast(seed, 25)

    work(5)
    t0 = time.perf_counter()
    work(2 * calls)
    one = time.perf_counter() - t0
    ts = [threading.Thread(target=work, args=(calls,)) for _ in range(2)]
    t0 = time.perf_counter()
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    two = time.perf_counter() - t0
    return one, two


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=os.path.join(REPO, "weights", "cmu.safetensors"))
    ap.add_argument("--motionpred", default=os.path.join(REPO, "build", "motionpred"))
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--threads", type=int, default=1, help="engine threads for part 1")
    ap.add_argument("--calls", type=int, default=300, help="forecasts per thread in part 2")
    ap.add_argument("--small", default=os.path.join(REPO, "tests", "fixtures", "valid_odd.safetensors"),
                    help="a tiny model for the layer's own cost")
    a = ap.parse_args()
    model = convmotion.Model.load(a.model)
    seed = convmotion.read_pose_csv(os.path.join(REPO, "data", "samples", "walking_1.txt"), every=2)[100:150]
    cpp, n_cpp = cpp_latency(a.motionpred, a.model, a.threads, a.seconds)
    py, n_py = python_latency(model, seed, a.threads, a.seconds)
    cpp2, _ = cpp_latency(a.motionpred, a.model, a.threads, a.seconds)  # again, to see the drift
    print(f"batch 1, 25 frames, {a.threads} engine thread(s), {os.path.basename(a.model)}:")
    print(f"  motionpred bench   median {cpp:.4f} ms ({n_cpp} calls); again after Python: {cpp2:.4f} ms")
    print(f"  Python forecast()  median {py:.4f} ms ({n_py} calls)")
    print(f"  Python / C++ = {py / cpp:.3f} (against the first C++ run), {py / cpp2:.3f} (the second)")
    # The layer's own cost per call, apart from the engine's: the same comparison on a tiny
    # model (a test fixture), where the forecast itself takes microseconds.
    small = convmotion.Model.load(a.small)
    sc = small.config
    tiny = np.random.RandomState(0).uniform(-1, 1, (sc["seed_length"], sc["raw_dim"])).astype(np.float32)
    c_small, _ = cpp_latency(a.motionpred, a.small, 1, a.seconds)
    p_small, _ = python_latency(small, tiny, 1, a.seconds)
    print(f"the Python layer's own cost, on {os.path.basename(a.small)} ({small.parameter_count} parameters):")
    print(f"  motionpred bench {c_small * 1e3:.1f} us, Python {p_small * 1e3:.1f} us a call: "
          f"{(p_small - c_small) * 1e3:.1f} us of conversion, checks and call, "
          f"{100 * (p_small - c_small) / cpp:.2f} % of the C++ forecast above")
    one, two = threads_speedup(model, seed, a.calls)
    print(f"two threads, each its own Forecaster(threads=1), {a.calls} forecasts each:")
    print(f"  one thread doing both shares {one:.2f} s, two threads {two:.2f} s: speed-up {one / two:.2f}x")


if __name__ == "__main__":
    main()
