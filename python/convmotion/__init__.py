"""convmotion: the ConvSeq2Seq human-motion forecaster (Li et al., CVPR 2018) from Python.

A thin layer over libconvmotion, the C++ engine: the same code as `motionpred`, the same
bits out. Arrays go in as NumPy arrays of any real dtype and layout (converted once to
C-contiguous float32) and come out as float32.

    import convmotion
    model = convmotion.Model.load("weights/cmu.safetensors")
    seed = convmotion.read_pose_csv("data/samples/walking_1.txt", every=2)[100:150]
    future = convmotion.Forecaster(model).forecast(seed, horizon=25)   # (25, 117)

Every failure raises convmotion.Error with the library's one-line message. The engine runs
with the GIL released, so Forecasters in different threads run in parallel; one Forecaster
serves one call at a time (a second thread waits for it).

Corpora: `python -m convmotion.batch --model M --input DIR --output DIR [--ray auto]`
(convmotion.batch; docs/PYTHON.md).
"""
from __future__ import annotations

import numbers

import numpy as np

from . import _convmotion as _c
from ._convmotion import Error, Model, __version__

__all__ = ["Error", "Model", "Forecaster", "StreamingForecaster", "read_pose_csv", "forward_kinematics",
           "skeleton", "__version__"]


def _as_float32(x, what: str) -> np.ndarray:
    """x as a C-contiguous float32 array (a copy only where the dtype or layout needs one);
    Error for what is not an array of real numbers."""
    try:
        a = np.asarray(x)
    except Exception as e:  # ragged lists and other things NumPy cannot make an array of
        raise Error(f"{what}: not an array of numbers ({type(e).__name__}: {e})") from None
    if a.dtype == object:
        try:
            a = a.astype(np.float64)
        except (TypeError, ValueError) as e:
            raise Error(f"{what}: not an array of numbers ({e})") from None
    if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer) or a.dtype == np.bool_):
        raise Error(f"{what}: dtype {a.dtype} is not a real number type")
    return np.ascontiguousarray(a, dtype=np.float32)


def _as_count(v, what: str, low: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise Error(f"{what} {v!r}: must be an integer")
    if v < low:
        raise Error(f"{what} {v}: must be at least {low}")
    if v > 2**31 - 1:
        raise Error(f"{what} {v}: must be below 2^31")
    return int(v)


def _model(m) -> Model:
    if not isinstance(m, Model):
        raise Error(f"model: {type(m).__name__} is not a convmotion.Model (use convmotion.Model.load(path))")
    return m


def _seeds(model: Model, seeds) -> tuple[np.ndarray, bool]:
    """-> ((batch, seed_length, raw_dim) float32, whether one seed was given). More than
    seed_length frames: the last seed_length, as `motionpred predict` takes them."""
    cfg = model.config
    n, width = cfg["seed_length"], cfg["raw_dim"]
    try:
        a = np.asarray(seeds)
    except Exception as e:
        raise Error(f"seeds: not an array of numbers ({type(e).__name__}: {e})") from None
    if a.ndim not in (2, 3):
        raise Error(f"seeds: shape {a.shape}: expected ({n}, {width}) or (batch, {n}, {width})")
    single = a.ndim == 2
    if a.shape[-1] != width:
        other = {117: "a CMU model", 99: "a Human3.6M model"}.get(a.shape[-1])
        hint = f" (poses of {a.shape[-1]} values are for {other})" if other else ""
        raise Error(f"seeds: {a.shape[-1]} values a frame, the model reads {width} (raw_dim){hint}")
    if a.shape[-2] < n:
        raise Error(f"seeds: {a.shape[-2]} frames, the model needs a seed of {n}")
    if not single and a.shape[0] == 0:
        raise Error("seeds: an empty batch")
    a = a[..., a.shape[-2] - n:, :]
    a = _as_float32(a, "seeds")
    return (a[None] if single else a), single


class Forecaster:
    """Forecasts for up to max_batch seeds a call, on `threads` threads (0: one per hardware
    thread). Scratch memory is sized once here; a call allocates only its result."""

    def __init__(self, model: Model, max_batch: int = 1, threads: int = 0):
        self._f = _c.Forecaster(_model(model), _as_count(max_batch, "max_batch"), _as_count(threads, "threads", 0))
        self.model = model

    @property
    def max_batch(self) -> int:
        return self._f.max_batch

    @property
    def threads(self) -> int:
        return self._f.threads

    def forecast(self, seeds, horizon: int = 25) -> np.ndarray:
        """seeds (seed_length, raw_dim) or (batch, seed_length, raw_dim) raw poses ->
        float32 (horizon, raw_dim) or (batch, horizon, raw_dim)."""
        a, single = _seeds(self.model, seeds)
        out = self._f.forecast(a, _as_count(horizon, "horizon"))
        return out[0] if single else out

    def classify(self, seeds) -> np.ndarray:
        """The action probabilities of the long-term encoder's class logits, in the order of
        model.classes: float32 (n_classes,) or (batch, n_classes)."""
        a, single = _seeds(self.model, seeds)
        p = self._f.classify(a)
        return p[0] if single else p


class StreamingForecaster:
    """One frame at a time, for control loops: push() each new raw pose; once `ready`
    (seed_length frames pushed), forecast() predicts from the last seed_length."""

    def __init__(self, model: Model):
        self._s = _c.StreamingForecaster(_model(model))
        self.model = model

    def push(self, frame) -> None:
        a = _as_float32(frame, "frame")
        width = self.model.config["raw_dim"]
        if a.shape != (width,):
            raise Error(f"frame: shape {a.shape}: expected ({width},), one raw pose")
        self._s.push(a)

    @property
    def ready(self) -> bool:
        return self._s.ready

    @property
    def frames_pushed(self) -> int:
        return self._s.frames_pushed

    def reset(self) -> None:
        self._s.reset()

    def forecast(self, horizon: int = 25) -> np.ndarray:
        return self._s.forecast(_as_count(horizon, "horizon"))


def read_pose_csv(path, every: int = 1, raw_dim: int | None = None) -> np.ndarray:
    """A pose file (comma-separated numbers, one frame a line; gzip-compressed too) as float32
    (frames, values), rows 0, every, 2 * every, ... (the dataset files want every=2).
    raw_dim: the width every line must have (default: the first line's)."""
    width = -1 if raw_dim is None else _as_count(raw_dim, "raw_dim")
    return _c.read_pose_csv(str(path), _as_count(every, "every"), width)


def forward_kinematics(frames, dataset: str, with_root: bool = False) -> np.ndarray:
    """Raw poses (frames, raw_dim) or (raw_dim,) of the "cmu" or "h36m" skeleton -> joint
    positions float32 (frames, joints, 3) or (joints, 3), in the skeleton's units (about mm).
    with_root adds raw[0:3], the root position, to every joint."""
    a = _as_float32(frames, "frames")
    single = a.ndim == 1
    if a.ndim not in (1, 2):
        raise Error(f"frames: shape {a.shape}: expected (frames, raw_dim) or (raw_dim,)")
    out = _c.forward_kinematics(a[None] if single else a, str(dataset), bool(with_root))
    return out[0] if single else out


def skeleton(dataset: str) -> dict:
    """The skeleton of "cmu" or "h36m": joints, raw_dim, parents, bones (pairs to draw), sides."""
    return _c.skeleton(str(dataset))
