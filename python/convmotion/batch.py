"""Forecast every pose file of a folder tree, in this process or on a Ray cluster.

    python -m convmotion.batch --model M --input DIR --output DIR [--every N] [--horizon H]
                               [--ray ADDRESS|auto] [--batch B] [--force]

Each file under --input (*.txt, *.csv, and the same gzip-compressed as *.gz) is read as
`motionpred predict` reads it (every --every-th row), its last seed_length frames are the
seed, and the forecast goes to the same relative path under --output with `.forecast.csv`
for its extension (the name `motionpred predict` gives: `walk/a.txt` -> `walk/a.forecast.csv`),
written through a temporary file and a rename, so an output that exists is complete.

- A rerun skips the outputs already there (--force redoes them).
- A file that cannot be forecast (unreadable, wrong width, too short, a NaN) is reported by
  name with the library's message and gets no output; the others go on.
- The exit status is 1 when any file failed (2 for a usage error), 0 otherwise; a summary
  closes the run.

Without --ray everything runs here, --batch files per engine call. With --ray, Ray Data
feeds batches of file names to actors that each load the model once and forecast on one CPU
(--ray auto starts a local Ray; an address such as ray://host:10001 or host:6379 joins an
existing cluster, whose nodes must see --model, --input and --output at the same paths).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from dataclasses import dataclass

POSE_SUFFIXES = (".txt", ".csv", ".txt.gz", ".csv.gz", ".gz")


def output_name(relative: str) -> str:
    """`motionpred predict`'s name for a forecast: the input's stem (its last extension
    dropped) + .forecast.csv, in the same relative folder."""
    head, name = os.path.split(relative)
    dot = name.rfind(".")
    stem = name if dot <= 0 else name[:dot]
    return os.path.join(head, stem + ".forecast.csv")


def find_inputs(root: str) -> list[str]:
    """Pose files under root, relative to it, sorted (hidden files and folders skipped)."""
    found = []
    for d, dirs, files in os.walk(root):
        dirs[:] = sorted(x for x in dirs if not x.startswith("."))
        for f in sorted(files):
            if not f.startswith(".") and f.endswith(POSE_SUFFIXES) and not f.endswith(".forecast.csv"):
                found.append(os.path.relpath(os.path.join(d, f), root))
    return found


def write_atomic(path: str, text: str) -> None:
    """text into path through a temporary file beside it, flushed, then renamed."""
    folder = os.path.dirname(path) or "."
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


@dataclass
class Job:
    model: str
    input_dir: str
    output_dir: str
    every: int
    horizon: int


class FileForecaster:
    """Loads the model once; forecast(relative paths) reads, forecasts (one engine call for
    all seeds that were read) and writes each, -> [(relative path, None or error message)]."""

    def __init__(self, job: Job, max_batch: int = 64, threads: int = 1):
        import convmotion

        self.cm = convmotion
        self.job = job
        self.model = convmotion.Model.load(job.model)
        self.max_batch = max_batch
        self.forecaster = convmotion.Forecaster(self.model, max_batch=max_batch, threads=threads)

    def forecast(self, relatives: list[str]) -> list[tuple[str, str | None]]:
        import numpy as np

        cm, cfg = self.cm, self.model.config
        results, seeds, good = {}, [], []
        for rel in relatives:
            path = os.path.join(self.job.input_dir, rel)
            try:
                frames = cm.read_pose_csv(path, every=self.job.every, raw_dim=cfg["raw_dim"])
                if len(frames) < cfg["seed_length"]:
                    raise cm.Error(f"{path}: {len(frames)} frames" +
                                   (f" after --every {self.job.every}" if self.job.every > 1 else "") +
                                   f", the model needs a seed of {cfg['seed_length']}")
                seeds.append(frames[-cfg["seed_length"]:])
                good.append(rel)
            except cm.Error as e:
                results[rel] = str(e)
        for i in range(0, len(good), self.max_batch):
            names = good[i:i + self.max_batch]
            batch = np.stack(seeds[i:i + self.max_batch])
            try:
                out = self.forecaster.forecast(batch, horizon=self.job.horizon)
            except cm.Error:  # one bad seed (a NaN) fails the call: find it, forecast the rest one by one
                out = None
            for k, rel in enumerate(names):
                try:
                    f = out[k] if out is not None else self.forecaster.forecast(batch[k], horizon=self.job.horizon)
                    write_atomic(os.path.join(self.job.output_dir, output_name(rel)), _c_format(cm, f))
                    results[rel] = None
                except cm.Error as e:
                    results[rel] = f"{os.path.join(self.job.input_dir, rel)}: {e}"
                except OSError as e:
                    results[rel] = f"{os.path.join(self.job.output_dir, output_name(rel))}: cannot write: {e}"
        return [(rel, results[rel]) for rel in relatives]


def _c_format(cm, frames) -> str:
    return cm._convmotion.format_pose_csv(frames)


class _RayActor:
    """The Ray Data actor: one model per actor, one CPU, batches of file names."""

    def __init__(self, job: Job, max_batch: int):
        self.f = FileForecaster(job, max_batch=max_batch, threads=1)

    def __call__(self, batch: dict) -> dict:
        import numpy as np

        done = self.f.forecast([str(p) for p in batch["path"]])
        return {"path": np.array([p for p, _ in done], dtype=object),
                "error": np.array(["" if e is None else e for _, e in done], dtype=object)}


def run_local(job: Job, todo: list[str], batch: int, progress) -> dict:
    f = FileForecaster(job, max_batch=batch, threads=0)
    out = {}
    for i in range(0, len(todo), batch):
        for rel, err in f.forecast(todo[i:i + batch]):
            out[rel] = err
            progress.update(1)
    return out


def run_ray(job: Job, todo: list[str], batch: int, address: str, progress) -> dict:
    try:
        import ray
    except ImportError:
        raise SystemExit("convmotion.batch: --ray needs Ray: pip install 'convmotion[ray]'") from None
    if not ray.is_initialized():
        ray.init(address=None if address == "auto" else address, include_dashboard=False,
                 log_to_driver=False, configure_logging=False)
    ctx = ray.data.DataContext.get_current()
    ctx.enable_progress_bars = False  # ours counts files
    workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
    ds = ray.data.from_items([{"path": p} for p in todo], override_num_blocks=max(1, min(len(todo), 4 * workers)))
    ds = ds.map_batches(_RayActor, fn_constructor_kwargs={"job": job, "max_batch": batch}, batch_size=batch,
                        concurrency=(1, workers), num_cpus=1, batch_format="numpy")
    out = {}
    for row in ds.iter_rows():
        out[str(row["path"])] = str(row["error"]) or None
        progress.update(1)
    return out


def parse(argv=None):
    ap = argparse.ArgumentParser(prog="python -m convmotion.batch", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, help="format-v1 weights file")
    ap.add_argument("--input", required=True, help="folder of pose files (searched recursively)")
    ap.add_argument("--output", required=True, help="folder receiving <relative path>.forecast.csv")
    ap.add_argument("--every", type=int, default=1, help="take every N-th row (the dataset files want 2)")
    ap.add_argument("--horizon", type=int, default=25, help="frames to forecast (25 = 1 s)")
    ap.add_argument("--ray", metavar="ADDRESS|auto", help="run on Ray: auto starts a local one")
    ap.add_argument("--batch", type=int, default=32, help="files per engine call (per Ray batch)")
    ap.add_argument("--force", action="store_true", help="forecast again files whose output exists")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    a = ap.parse_args(argv)
    for name, low in (("every", 1), ("horizon", 1), ("batch", 1)):
        if getattr(a, name) < low:
            ap.error(f"--{name} {getattr(a, name)}: must be at least {low}")
    if not os.path.isdir(a.input):
        ap.error(f"--input {a.input}: no such folder")
    if not os.path.isfile(a.model):
        ap.error(f"--model {a.model}: no such file")
    if os.path.abspath(a.output) == os.path.abspath(a.input):
        ap.error("--output must not be the --input folder")
    return a


def main(argv=None) -> int:
    a = parse(argv)
    import convmotion

    try:  # a bad model fails before any file is touched
        convmotion.Model.load(a.model)
    except convmotion.Error as e:
        print(f"convmotion.batch: {e}", file=sys.stderr)
        return 1
    job = Job(os.path.abspath(a.model), os.path.abspath(a.input), os.path.abspath(a.output), a.every, a.horizon)
    inputs = find_inputs(job.input_dir)
    todo = [r for r in inputs if a.force or not os.path.exists(os.path.join(job.output_dir, output_name(r)))]
    skipped = len(inputs) - len(todo)
    from tqdm import tqdm

    t0 = time.perf_counter()
    with tqdm(total=len(todo), unit="file", disable=a.quiet or None, file=sys.stderr) as progress:
        res = run_ray(job, todo, a.batch, a.ray, progress) if a.ray else run_local(job, todo, a.batch, progress)
    dt = time.perf_counter() - t0
    failed = {r: e for r, e in res.items() if e}
    for r in sorted(failed):
        print(f"convmotion.batch: failed: {failed[r]}", file=sys.stderr)
    ok = len(res) - len(failed)
    print(f"convmotion.batch: {ok} forecast, {len(failed)} failed, {skipped} skipped (output already there) "
          f"of {len(inputs)} files in {dt:.1f} s" + (f"; failed: {', '.join(sorted(failed))}" if failed else ""),
          file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
