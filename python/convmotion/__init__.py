"""convmotion: the ConvSeq2Seq human-motion forecaster (Li et al., CVPR 2018) from Python.

A thin layer over libconvmotion, the C++ engine: the same code as `motionpred`, the same
bits out. Arrays go in as NumPy arrays of any real dtype and layout (converted once to
C-contiguous float32) and come out as float32.

    import convmotion
    model = convmotion.Model.load("cmu")            # the CMU model shipped in the package
    seed = convmotion.read_pose_csv("walking_1.txt", every=2)[100:150]
    future = convmotion.Forecaster(model).forecast(seed, horizon=25)   # (25, 117)

Every failure raises convmotion.Error (a ValueError) with the library's one-line message.
A forecast that leaves the training data's range warns (TrainingRangeWarning), as
`motionpred predict` does. The engine runs with the GIL released, so Forecasters in
different threads run in parallel; one Forecaster serves one call at a time.

Tracker positions (a 17-joint, z-up, metres stream, say): convmotion.TrackerForecaster.

A positions model (model.representation == "positions": its frames are x, y, z in mm of
model.joints, relative to the root) forecasts positions directly: seeds (seed_length,
joints, 3) give (horizon, joints, 3), seeds (seed_length, 3 * joints) give (horizon,
3 * joints). The angle-only helpers (PositionsSolver, world_positions,
Forecaster.forecast_positions) refuse it with an Error saying so.

Also: convmotion.models (the shipped models), convmotion.datasets (the CMU and Human3.6M
folder layouts), convmotion.eval (the paper's evaluation, as `motionpred eval`),
convmotion.ray (Ray Data), convmotion.plot (matplotlib, the [plot] extra) and
`python -m convmotion.batch` for folders of pose files (docs/PYTHON.md).
"""
from __future__ import annotations

import hashlib
import numbers
import os
import warnings
from typing import Any, Optional, Union

import numpy as np

from . import _convmotion as _c
from ._convmotion import Error, __version__

__all__ = ["Error", "TrainingRangeWarning", "ResearchLicenceWarning", "Model", "Forecaster",
           "StreamingForecaster", "PositionsSolver", "TrackerForecaster", "TrackerFit", "TrackerForecast",
           "JointSet", "joint_set", "read_pose_csv", "forward_kinematics", "world_positions", "skeleton",
           "DIVERGENCE_THRESHOLD", "__version__"]

PathLike = Union[str, "os.PathLike[str]"]

#: A forecast frame whose largest |(x - mean) / std| over the dims the network reads exceeds
#: this has left the training data's range (no frame of the CMU data reaches 32.5).
DIVERGENCE_THRESHOLD: float = float(_c.DIVERGENCE_THRESHOLD)

Error.__doc__ = ("Every failure of the library: its one-line message, naming what is wrong and where "
                 "(file, line, column, tensor, joint). A subclass of ValueError.")


class TrainingRangeWarning(UserWarning):
    """A forecast left the training data's range: from the frame named on, its values mean
    nothing. `warnings.simplefilter("error", TrainingRangeWarning)` turns it into an error."""


class ResearchLicenceWarning(UserWarning):
    """A model trained on Human3.6M was loaded: that data's licence allows academic research
    only, and so does the model's."""


def _fspath(path: PathLike, what: str) -> str:
    try:
        p = os.fspath(path)
    except TypeError:
        raise Error(f"{what}: {type(path).__name__} is not a path (str or os.PathLike)") from None
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    return p


def _as_float32(x: Any, what: str) -> np.ndarray:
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


def _as_count(v: Any, what: str, low: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise Error(f"{what} {v!r}: must be an integer")
    n = int(v)
    if n < low:
        raise Error(f"{what} {n}: must be at least {low}")
    if n > 2**31 - 1:
        raise Error(f"{what} {n}: must be below 2^31")
    return n


_research_warned: "set[str]" = set()


class Model:
    """A loaded, checked format-v1 model: immutable, shared by any number of Forecasters and
    threads. Made by Model.load(path or name); pickled by where it came from (the shipped
    model's name, or the file's absolute path, with the file's SHA-256 checked on unpickling),
    so closures over one travel to Ray workers that see the same file."""

    __slots__ = ("_m", "_source", "_path", "_sha256")
    _m: _c.Model  # the compiled model
    _source: str  # what load() was given: a shipped model's name or the absolute path
    _path: str
    _sha256: Optional[str]

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        raise TypeError("convmotion.Model: use convmotion.Model.load(path) (or Model.load(\"cmu\"))")

    @classmethod
    def load(cls, path: PathLike) -> "Model":
        """Loads and checks a format-v1 .safetensors weights file, every tensor against the
        config before any is used (docs/FORMAT.md); Error naming the file and what is wrong.
        A bare shipped-model name ("cmu") loads convmotion.models.path(name) (a file called
        that is "./cmu"). A Human3.6M model warns ResearchLicenceWarning once per file."""
        from . import models

        source = _fspath(path, "path")
        file = models.path(source) if source in models.NAMES else os.path.abspath(source)
        m = object.__new__(cls)
        m._m = _c.Model.load(file)
        m._source = source if source in models.NAMES else file
        m._path = file
        m._sha256 = None  # computed when first asked (pickling)
        if m._m.config.get("dataset") == "h36m" and file not in _research_warned:
            _research_warned.add(file)
            warnings.warn(f"{file}: {models.H36M_LICENCE}", ResearchLicenceWarning, stacklevel=2)
        return m

    @property
    def path(self) -> str:
        """The absolute path of the file this model was loaded from."""
        return self._path

    @property
    def config(self) -> "dict[str, Any]":
        """The file's configuration: raw_dim, input_dim, seed_length, long_frames, window,
        channels, kernel, stride, padding, leaky_slope, hidden, decoder_hidden, classes,
        frame_ms, dataset, and what a frame holds (docs/FORMAT.md): representation
        ("angles" or "positions"), joints (a positions model's, in frame order; [] for
        angles), units ("mm"; None for angles), coordinates ("root"; None for angles)."""
        return self._m.config

    @property
    def representation(self) -> str:
        """What a frame holds: "angles" (a raw pose: root position, one exponential map per
        joint) or "positions" (x, y, z in mm of each of `joints`, relative to the root)."""
        return str(self._m.config["representation"])

    @property
    def joints(self) -> "list[str]":
        """A positions model's joints, in the order of a frame's values; [] for angles."""
        return list(self._m.config["joints"])

    @property
    def classes(self) -> "list[str]":
        """The action names of the long-term encoder's class logits (may be empty)."""
        return self._m.classes

    @property
    def dataset(self) -> str:
        """The config's dataset: "cmu", "h36m" (or what the file names)."""
        return str(self._m.config.get("dataset", ""))

    @property
    def raw_dim(self) -> int:
        """Values a raw pose has (117 for CMU, 99 for Human3.6M)."""
        return int(self._m.config["raw_dim"])

    @property
    def seed_length(self) -> int:
        """Frames a seed has (50 for the shipped models)."""
        return int(self._m.config["seed_length"])

    @property
    def frame_ms(self) -> int:
        """Milliseconds between two frames the model reads (40: 25 Hz)."""
        return int(self._m.config["frame_ms"])

    @property
    def parameter_count(self) -> int:
        """The network's weights (3,373,390 for CMU, 5,925,061 for Human3.6M), without norm.*."""
        return int(self._m.parameter_count)

    @property
    def mean_pose(self) -> np.ndarray:
        """The training data's mean raw pose (norm.mean), float32 (raw_dim,)."""
        return self._m.mean_pose()

    @property
    def pose_covariance(self) -> np.ndarray | None:
        """The training poses' covariance, float32 (raw_dim, raw_dim), where the file carries
        one (prior.pose_covariance, as the shipped CMU model does): the prior TrackerForecaster
        fits with. None otherwise."""
        return self._m.pose_covariance()

    def multiply_adds(self, horizon: int) -> int:
        """Multiply-adds of one forecast of `horizon` frames at batch 1, counted naively."""
        return int(self._m.multiply_adds(_as_count(horizon, "horizon")))

    def normalized_extent(self, poses: Any) -> np.ndarray:
        """How far raw poses (frames, raw_dim) lie from the training data: per frame, the
        largest |(x - mean) / std| over the dims the network reads (+inf for a non-finite
        value), float32 (frames,). Above DIVERGENCE_THRESHOLD a frame means nothing. A
        positions model's frames may also come as (frames, joints, 3)."""
        a = _as_float32(poses, "poses")
        if a.ndim >= 2 and a.shape[-2:] == (len(self.joints), 3) and self.representation == "positions":
            a = a.reshape(*a.shape[:-2], self.raw_dim)
        single = a.ndim == 1
        out = self._m.normalized_extent(a[None] if single else a)
        return out[0] if single else out

    def left_training_range(self, poses: Any) -> Optional[int]:
        """The first frame (0-based) of raw poses (frames, raw_dim) past DIVERGENCE_THRESHOLD,
        or None when every frame stays in the training data's range."""
        over = np.nonzero(~(self.normalized_extent(poses) <= DIVERGENCE_THRESHOLD))[0]
        return int(over[0]) if len(over) else None

    def sha256(self) -> str:
        """The SHA-256 of the model file (hex), as read now; the pickle carries it."""
        if self._sha256 is None:
            h = hashlib.sha256()
            with open(self._path, "rb") as f:
                for block in iter(lambda: f.read(1 << 20), b""):
                    h.update(block)
            self._sha256 = h.hexdigest()
        return self._sha256

    def __reduce__(self) -> "tuple[Any, tuple[str, str]]":
        return (_unpickle_model, (self._source, self.sha256()))

    def __repr__(self) -> str:
        cfg = self._m.config
        frame = (f"positions of {len(cfg['joints'])} joints (mm, root-relative)" if cfg["representation"] == "positions"
                 else f"{cfg['raw_dim']} values a frame")
        return (f"<convmotion.Model {self._source!r}: {cfg.get('dataset')}, {frame}, "
                f"seed {cfg['seed_length']} frames of {cfg['frame_ms']} ms, {len(cfg['classes'])} classes, "
                f"{self.parameter_count:,} parameters>")


def _unpickle_model(source: str, sha256: str) -> Model:
    m = Model.load(source)
    if m.sha256() != sha256:
        raise Error(f"{m.path}: not the model that was pickled (SHA-256 {m.sha256()[:12]}..., "
                    f"pickled {sha256[:12]}...): every worker must see the same file")
    return m


def _model(m: Any) -> Model:
    if not isinstance(m, Model):
        raise Error(f"model: {type(m).__name__} is not a convmotion.Model (use convmotion.Model.load(path))")
    return m


def _positions_only(model: Model, what: str) -> None:
    """Error for an angle-only helper given a positions model."""
    if model.representation == "positions":
        raise Error(f"{what}: {model.path} is a positions model (its frames hold x, y, z in mm of its "
                    f"{len(model.joints)} joints, root-relative; its forecast is already positions), "
                    f"{what} is for an angles model")


def _frames_of_kind(model: Model, a: np.ndarray, what: str, shapes: str) -> "tuple[np.ndarray, bool]":
    """A positions model's frames given as (..., joints, 3) -> (..., raw_dim) and True; any
    other array as it is and False. Error, saying which kind the model reads, for frames of
    the other kind: joint positions given to an angles model, an angle pose to a positions one."""
    width, joints = model.raw_dim, model.joints
    if model.representation == "positions":
        if a.ndim >= 2 and a.shape[-2:] == (len(joints), 3):
            return a.reshape(*a.shape[:-2], width), True
        if a.ndim >= 1 and a.shape[-1] != width:
            other = {117: "a CMU angles model's raw pose", 99: "a Human3.6M angles model's raw pose"}.get(a.shape[-1])
            hint = f" ({a.shape[-1]} values are {other})" if other else ""
            raise Error(f"{what}: shape {a.shape}: the model is a positions model, a frame is x, y, z in mm of its "
                        f"{len(joints)} joints ({len(joints)}, 3) or {width} values; expected {shapes}{hint}")
        return a, False
    if a.ndim >= 1 and a.shape[-1] != width:
        hint = ""
        if a.shape[-1] == 3:
            hint = (f" (frames of (joints, 3) are joint positions: a positions model reads those; this one reads "
                    f"raw angle poses, or use PositionsSolver)")
        else:
            other = {117: "a CMU model", 99: "a Human3.6M model"}.get(a.shape[-1])
            hint = f" (poses of {a.shape[-1]} values are for {other})" if other else ""
        raise Error(f"{what}: {a.shape[-1]} values a frame, the model reads {width} (raw_dim, angles){hint}")
    return a, False


def _seeds(model: Model, seeds: Any) -> "tuple[np.ndarray, bool, bool]":
    """-> ((batch, seed_length, raw_dim) float32, whether one seed was given, whether a
    positions model's frames came as (joints, 3)). More than seed_length frames: the last
    seed_length, as `motionpred predict` takes them."""
    n, width = model.seed_length, model.raw_dim
    try:
        a = np.asarray(seeds)
    except Exception as e:
        raise Error(f"seeds: not an array of numbers ({type(e).__name__}: {e})") from None
    shapes = f"({n}, {width}) or (batch, {n}, {width})"
    if model.representation == "positions":
        shapes += f", or ({n}, {len(model.joints)}, 3) or (batch, {n}, {len(model.joints)}, 3)"
    a, by_joint = _frames_of_kind(model, a, "seeds", shapes)
    if a.ndim not in (2, 3):
        raise Error(f"seeds: shape {a.shape}: expected {shapes}")
    single = a.ndim == 2
    if a.shape[-2] < n:
        raise Error(f"seeds: {a.shape[-2]} frames, the model needs a seed of {n}")
    if not single and a.shape[0] == 0:
        raise Error("seeds: an empty batch")
    a = a[..., a.shape[-2] - n:, :]
    a = _as_float32(a, "seeds")
    return (a[None] if single else a), single, by_joint


def _as_given(model: Model, out: np.ndarray, by_joint: bool) -> np.ndarray:
    """A forecast (..., raw_dim) in the layout its seed came in: (..., joints, 3) when by_joint."""
    return out.reshape(*out.shape[:-1], len(model.joints), 3) if by_joint else out


def _range_message(model: Model, forecast: np.ndarray, what: str) -> Optional[str]:
    """motionpred's warning for a forecast (horizon, raw_dim) that leaves the training range."""
    extent = model.normalized_extent(forecast)
    over = np.nonzero(~(extent <= DIVERGENCE_THRESHOLD))[0]
    if not len(over):
        return None
    k = int(over[0])
    return (f"{what}the forecast leaves the training data's range at frame {k + 1} of {len(extent)} "
            f"(max |normalized value| {float(extent[k]):.6g} > {DIVERGENCE_THRESHOLD:g}); "
            "the frames from there on are not meaningful")


def _warn_range(model: Model, out: np.ndarray, single: bool) -> None:
    batch = out[None] if single else out
    for i, f in enumerate(batch):
        msg = _range_message(model, f, "" if single else f"sequence {i}: ")
        if msg:
            warnings.warn(msg, TrainingRangeWarning, stacklevel=3)


# Measured on this project's 2-core host under its usual load (docs/PYTHON.md, "Threads"):
# threads=1 took 3.84 ms a batch-1 forecast against 15.5 ms with threads=0 (both cores), and
# tied at batch 32 with max_batch 8 (217 against 215 ms); one thread is also what a Ray actor
# or a web worker should use.
DEFAULT_THREADS = 1
DEFAULT_MAX_BATCH = 8


class Forecaster:
    """Forecasts any number of seeds a call, in chunks of max_batch (its scratch memory is
    sized for that once, here; a call allocates only its result), on `threads` threads
    (0: one per hardware thread; the default 1 was the fastest measured, docs/PYTHON.md).
    Results are bit-identical whatever max_batch and threads are. Pickled (for Ray), it
    becomes a fresh Forecaster of the same model and settings."""

    def __init__(self, model: Model, max_batch: int = DEFAULT_MAX_BATCH, threads: int = DEFAULT_THREADS) -> None:
        self.model: Model = _model(model)
        self._asked = (_as_count(max_batch, "max_batch"), _as_count(threads, "threads", 0))
        self._f = _c.Forecaster(model._m, *self._asked)

    def __reduce__(self) -> "tuple[Any, tuple[Any, ...]]":
        # A fresh Forecaster of the same model and settings (it holds no state but scratch).
        return (Forecaster, (self.model, *self._asked))

    @property
    def max_batch(self) -> int:
        """Seeds one engine pass takes; larger batches run in chunks of this many."""
        return self._f.max_batch

    @property
    def threads(self) -> int:
        """Threads a forecast runs on, the caller's included."""
        return self._f.threads

    def forecast(self, seeds: Any, horizon: int = 25) -> np.ndarray:
        """seeds (seed_length, raw_dim) or (batch, seed_length, raw_dim) raw poses (more
        frames: their last seed_length) -> float32 (horizon, raw_dim) or (batch, horizon,
        raw_dim). A positions model's seed frames may also be (joints, 3), x, y, z mm
        root-relative: the forecast is then (horizon, joints, 3) or (batch, horizon, joints,
        3). Warns TrainingRangeWarning for a forecast that leaves the training range."""
        a, single, by_joint = _seeds(self.model, seeds)
        out = self._f.forecast(a, _as_count(horizon, "horizon"))
        out = out[0] if single else out
        _warn_range(self.model, out, single)
        return _as_given(self.model, out, by_joint)

    def classify(self, seeds: Any) -> np.ndarray:
        """The action probabilities of the long-term encoder's class logits, in the order of
        model.classes: float32 (n_classes,) or (batch, n_classes)."""
        a, single, _ = _seeds(self.model, seeds)
        p = self._f.classify(a)
        return p[0] if single else p

    def forecast_positions(self, positions: Any, horizon: int = 25, *, every: int = 1) -> np.ndarray:
        """Positions in, positions out, as `motionpred predict --input-format positions
        --output-format positions`: world-frame joint positions (frames, joints, 3) in mm,
        `every`-th row a model frame (rows frame_ms / every apart), solved into raw poses
        (PositionsSolver), the last seed_length model frames forecast, and the forecast's
        joint positions (horizon, joints, 3) mm in the input's world frame returned. An
        angles model's helper: a positions model takes its root-relative positions in
        forecast() directly (Error here)."""
        _positions_only(self.model, "Forecaster.forecast_positions")
        every = _as_count(every, "every")
        solver = PositionsSolver(self.model)
        raw, _, rotations, translations = solver.solve(positions, frame_ms=self.model.frame_ms / every,
                                                       with_roots=True)
        kept = np.arange(0, len(raw), every)
        if len(kept) < self.model.seed_length:
            raise Error(f"positions: {len(kept)} frames" + (f" after every {every}" if every > 1 else "") +
                        f", the model needs a seed of {self.model.seed_length}")
        last = int(kept[-1])
        future = self.forecast(raw[kept], horizon)
        return world_positions(self.model, future, root=(rotations[last], translations[last]))

    def __repr__(self) -> str:
        return f"<convmotion.Forecaster of {self.model!r}, max_batch {self.max_batch}, threads {self.threads}>"


class StreamingForecaster:
    """One frame at a time, for control loops: push() each new raw pose; once `ready`
    (seed_length frames pushed), forecast() predicts from the last seed_length, reusing the
    work done for earlier frames. The result equals Forecaster.forecast over the same frames.
    A positions model's frame is its joints' x, y, z (mm, root-relative): (joints, 3) or
    (raw_dim,); its forecast comes in the layout of the last frame pushed."""

    def __init__(self, model: Model) -> None:
        self.model: Model = _model(model)
        self._s = _c.StreamingForecaster(model._m)
        self._by_joint = False

    def push(self, frame: Any) -> None:
        """Appends one raw pose (raw_dim values, all finite; Error otherwise, nothing changed);
        a positions model's frame may also be (joints, 3)."""
        a = _as_float32(frame, "frame")
        width = self.model.raw_dim
        shapes = f"({width},)" + (f" or ({len(self.model.joints)}, 3)" if self.model.representation == "positions"
                                  else ", one raw pose")
        by_joint = False
        if self.model.representation == "positions" or a.shape[-1:] == (3,):  # (else: the shape says it)
            a, by_joint = _frames_of_kind(self.model, a, "frame", shapes)
        if a.shape != (width,):
            raise Error(f"frame: shape {a.shape}: expected {shapes}")
        self._s.push(a)
        self._by_joint = by_joint

    @property
    def ready(self) -> bool:
        """Whether at least seed_length frames have been pushed."""
        return self._s.ready

    @property
    def frames_pushed(self) -> int:
        """Frames pushed since construction or reset()."""
        return self._s.frames_pushed

    def reset(self) -> None:
        """Forgets every frame pushed."""
        self._s.reset()

    def forecast(self, horizon: int = 25) -> np.ndarray:
        """float32 (horizon, raw_dim) from the last seed_length frames pushed (Error when not
        ready); (horizon, joints, 3) for a positions model whose last frame came so. Warns
        TrainingRangeWarning for a forecast that leaves the training range."""
        out = self._s.forecast(_as_count(horizon, "horizon"))
        _warn_range(self.model, out, True)
        return _as_given(self.model, out, self._by_joint)

    def __repr__(self) -> str:
        return f"<convmotion.StreamingForecaster of {self.model!r}, {self.frames_pushed} frames pushed>"


class PositionsSolver:
    """World-frame joint positions (mm) -> the model's raw poses, by the library's solver
    (the one `motionpred predict --input-format positions` runs): started from the model's
    mean pose and training statistics, carrying its state from call to call, so solving a
    tracker's frames a call at a time gives what one call over all of them gives.

    The skeleton is the model's dataset's (38 CMU joints, 32 Human3.6M joints, in
    skeleton(dataset)["joint_names"] order), every joint given, at its bone lengths. What a
    real tracker sends (its own joints, some missing, other units and axes) is for
    TrackerForecaster. An angles model's: a positions model reads positions as they are
    (Error here)."""

    def __init__(self, model: Model) -> None:
        self.model: Model = _model(model)
        _positions_only(self.model, "PositionsSolver")
        self._p = _c.PositionsSolver(model._m)
        self._joints = int(_c.skeleton(model.dataset)["joints"])

    def solve(self, positions: Any, frame_ms: Optional[float] = None, *, with_roots: bool = False) -> Any:
        """positions (frames, joints, 3) or (frames, 3 * joints) mm, `frame_ms` apart
        (default: the model's) -> raw float32 (frames, raw_dim). with_roots: -> (raw, fit
        (frames,) mm, the root's world rotation (frames, 3, 3) and translation (frames, 3)
        after each frame), what world_positions(root=...) continues from. Error (naming the
        frame and joint) for a bone no rotation can reach; the state is then unchanged."""
        a = _as_float32(positions, "positions")
        if a.ndim == 2 and a.shape[1] == 3 * self._joints:
            a = a.reshape(len(a), self._joints, 3)
        if a.ndim != 3 or a.shape[1:] != (self._joints, 3):
            raise Error(f"positions: shape {a.shape}: expected (frames, {self._joints}, 3) or "
                        f"(frames, {3 * self._joints}) for the {self.model.dataset} skeleton")
        ms = float(self.model.frame_ms if frame_ms is None else frame_ms)
        if not ms > 0 or not np.isfinite(ms):
            raise Error(f"frame_ms {frame_ms!r}: must be a positive number")
        raw, fit, rotations, translations = self._p.solve(np.ascontiguousarray(a), ms)
        return (raw, fit, rotations, translations) if with_roots else raw

    @property
    def frames_solved(self) -> int:
        """Frames solved since construction or reset()."""
        return self._p.frames_solved

    def reset(self) -> None:
        """Starts again from the model's mean pose, the root at the origin."""
        self._p.reset()

    def __repr__(self) -> str:
        return f"<convmotion.PositionsSolver for {self.model!r}, {self.frames_solved} frames solved>"


def read_pose_csv(path: PathLike, every: int = 1, raw_dim: Optional[int] = None) -> np.ndarray:
    """A pose file (comma-separated numbers, one frame a line; gzip-compressed too; a first
    line of column names skipped) as float32 (frames, values), rows 0, every, 2 * every, ...
    (the dataset files want every=2), by the library's strict reader: Error naming the
    file, line and column. raw_dim: the width every line must have (default: the first's)."""
    width = -1 if raw_dim is None else _as_count(raw_dim, "raw_dim")
    frames, _ = _c.read_pose_file(_fspath(path, "path"), _as_count(every, "every"), width)
    return frames


def forward_kinematics(frames: Any, dataset: str, with_root: bool = False) -> np.ndarray:
    """Raw poses (frames, raw_dim) or (raw_dim,) of the "cmu" or "h36m" skeleton -> joint
    positions float32 (frames, joints, 3) or (joints, 3), in the skeleton's units (about mm),
    each frame on its own. with_root adds raw[0:3], the root position, to every joint; for
    positions in the world frame, with the root's motion integrated, see world_positions."""
    a = _as_float32(frames, "frames")
    single = a.ndim == 1
    if a.ndim not in (1, 2):
        raise Error(f"frames: shape {a.shape}: expected (frames, raw_dim) or (raw_dim,)")
    out = _c.forward_kinematics(a[None] if single else a, str(dataset), bool(with_root))
    return out[0] if single else out


def world_positions(model: Model, poses: Any, *, seed: Any = None, root: Any = None) -> np.ndarray:
    """Raw poses (frames, raw_dim) of `model` -> world-frame joint positions float32 (frames,
    joints, 3) in millimetres, the root's translation (and, for Human3.6M, its integrated
    motion) included, as `motionpred predict --output-format positions` writes them.
    seed: the raw seed the poses were forecast from; its root is integrated first, so the
    forecast continues where the seed left off. root: (rotation (3, 3), translation (3,))
    to start from instead (what PositionsSolver.solve(with_roots=True) gives). An angles
    model's: a positions model's forecast already is positions (Error here)."""
    m = _model(model)
    _positions_only(m, "world_positions")
    a = _as_float32(poses, "poses")
    if a.ndim != 2:
        raise Error(f"poses: shape {a.shape}: expected (frames, {m.raw_dim})")
    if seed is not None and root is not None:
        raise Error("world_positions: give seed or root, not both")
    if seed is not None:
        return _c.forecast_positions(m._m, _as_float32(seed, "seed"), a)
    rotation, translation = (np.eye(3), np.zeros(3)) if root is None else root
    return _c.world_positions(m._m, a, np.ascontiguousarray(rotation, dtype=np.float64),
                              np.ascontiguousarray(translation, dtype=np.float64))


def skeleton(dataset: str) -> "dict[str, Any]":
    """The skeleton of "cmu" or "h36m": name, joints, raw_dim, parents, joint_names, bones
    (pairs of joints to draw) and sides ("left", "right", "centre" per joint)."""
    return _c.skeleton(str(dataset))


def format_pose_csv(frames: Any) -> str:
    """The text `motionpred predict` writes for frames (rows, values): each float's shortest
    round-trip decimal, comma-separated, one row a line."""
    a = _as_float32(frames, "frames")
    if a.ndim != 2:
        raise Error(f"frames: shape {a.shape}: expected (rows, values)")
    return _c.format_pose_csv(a)


from . import datasets, eval, models  # noqa: E402  (they use the names above)
from .trackers import JointSet, TrackerFit, TrackerForecast, TrackerForecaster, joint_set  # noqa: E402
