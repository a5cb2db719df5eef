"""Adds the training data's pose covariance to an angle model's weights file.

    tools/.venv/bin/python -m tools.pose_prior --weights weights/cmu.safetensors \\
        --data ../shared/data/cmu_mocap --output weights/cmu.safetensors [--extra-walking]

The tensor `prior.pose_covariance` (F32, [raw_dim, raw_dim]) is the covariance of the raw
training frames the file's normalization statistics came from (the same files and frames:
every row of each training file of the model's actions, population covariance), so its
mean is the file's `norm.mean`; the tool checks that before it writes. With
`--extra-walking` (CMU; for a model a stage of which trained on train/walking_extra, as the
shipped one's third did: scripts/reship.sh reads that from the provenance) those files'
frames are added, and the tensor is their second moment about `norm.mean`, where the fit
centres its prior. TrackerForecaster
reads it as a Gaussian prior over the joints' rotations: a rotation that the tracker's
joints leave open (a twist, a spine bend shared by several joints, a hand no landmark
shows) goes where the training poses put it given the rotations the tracker does show
(docs/API.md, "Forecasts from tracker positions"). Format v1 readers that do not know the
tensor ignore it (docs/FORMAT.md). Everything else in the file is copied unchanged; a
failure leaves no output (and an existing one unchanged).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np
from safetensors import safe_open

from tools import data as D
from tools.export import FORMAT, FORMAT_VERSION, serialize

TENSOR = "prior.pose_covariance"


def training_frames(root: str, layout: D.Layout, actions, extra_walking: bool = False):
    """-> (the raw frames the statistics come from, the train/walking_extra frames or None)."""
    stats_files, _ = D._stats_and_train_files(root, layout, actions)
    if not stats_files:
        raise FileNotFoundError(f"no training data under {root}")
    raw = np.concatenate([D.read_raw(f, layout.raw_dim) for f in stats_files], axis=0)
    extra = None
    if extra_walking:
        files = D.list_files(root, "train", "walking_extra")
        if layout is not D.CMU or not files:
            raise FileNotFoundError(f"no train/walking_extra under {root} (CMU only)")
        extra = np.concatenate([D.read_raw(f, layout.raw_dim) for f in files], axis=0)
    return raw, extra


def with_prior(weights: str, root: str, extra_walking: bool = False) -> bytes:
    with safe_open(weights, framework="np") as f:
        meta = f.metadata() or {}
        if meta.get("format") != FORMAT or meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{weights}: not a convmotion format-v1 file")
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    cfg = json.loads(meta["config"])
    if cfg.get("representation", "angles") != "angles":
        raise ValueError(f"{weights}: a {cfg['representation']} model: the pose prior is over joint rotations")
    layout = {"cmu": D.CMU, "h36m": D.H36M}.get(cfg.get("dataset"))
    if layout is None:
        raise ValueError(f"{weights}: config.dataset {cfg.get('dataset')!r}: cmu or h36m")
    raw, extra = training_frames(root, layout, cfg["classes"] if layout is D.CMU else layout.actions, extra_walking)
    stored = tensors["norm.mean"].astype(np.float64)
    gap = np.abs(raw.mean(axis=0) - stored).max()
    if gap > 1e-4 * max(1.0, np.abs(stored).max()):
        raise ValueError(f"{weights}: the training frames under {root} have a mean {gap:.3g} from the file's "
                         "norm.mean: not the data the model was trained on")
    # About the file's mean, which the fit's prior is centred on: with walking_extra's frames
    # added (not in the statistics) the second moment about it, not about their own mean.
    frames = raw if extra is None else np.concatenate([raw, extra], axis=0)
    centred = frames - stored
    cov = centred.T @ centred / frames.shape[0]
    tensors[TENSOR] = np.ascontiguousarray(((cov + cov.T) / 2).astype(np.float32))
    return serialize(tensors, meta)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", required=True, help="an angle model's format-v1 file")
    ap.add_argument("--data", required=True, help="its dataset's root (cmu_mocap or h36m)")
    ap.add_argument("--output", required=True, help="where the file with the prior goes (may be --weights)")
    ap.add_argument("--extra-walking", action="store_true",
                    help="CMU: also train/walking_extra's frames, for a model trained on them (train.py --extra-walking)")
    a = ap.parse_args(argv)
    try:
        out = with_prior(a.weights, a.data, a.extra_walking)
    except (ValueError, FileNotFoundError, KeyError, OSError) as e:
        print(f"pose_prior: {e}", file=sys.stderr)
        return 1
    tmp = f"{a.output}.tmp-{os.getpid()}"
    try:
        with open(tmp, "wb") as f:
            f.write(out)
        os.replace(tmp, a.output)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    print(f"pose_prior: {a.output}: {TENSOR} added")
    return 0


if __name__ == "__main__":
    sys.exit(main())
