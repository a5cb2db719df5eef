# Type stubs of the convmotion package (the classes of __init__.py and the compiled Model).
from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str

class Error(Exception):
    """Every failure of the library: its one-line message (what is wrong and where)."""

class Model:
    @staticmethod
    def load(path: str) -> Model:
        """Loads and checks a format-v1 .safetensors weights file (Error when it is bad)."""
    @property
    def config(self) -> dict[str, Any]:
        """raw_dim, input_dim, seed_length, long_frames, window, channels, kernel, stride,
        padding, leaky_slope, hidden, decoder_hidden, classes, frame_ms, dataset."""
    @property
    def classes(self) -> list[str]: ...
    @property
    def parameter_count(self) -> int: ...
    def multiply_adds(self, horizon: int) -> int: ...

class Forecaster:
    model: Model
    def __init__(self, model: Model, max_batch: int = 1, threads: int = 0) -> None: ...
    @property
    def max_batch(self) -> int: ...
    @property
    def threads(self) -> int: ...
    def forecast(self, seeds: npt.ArrayLike, horizon: int = 25) -> npt.NDArray[np.float32]:
        """(seed_length, raw_dim) -> (horizon, raw_dim); (batch, seed_length, raw_dim) ->
        (batch, horizon, raw_dim). Longer seeds: their last seed_length frames."""
    def classify(self, seeds: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """Action probabilities in the order of model.classes."""

class StreamingForecaster:
    model: Model
    def __init__(self, model: Model) -> None: ...
    def push(self, frame: npt.ArrayLike) -> None: ...
    @property
    def ready(self) -> bool: ...
    @property
    def frames_pushed(self) -> int: ...
    def reset(self) -> None: ...
    def forecast(self, horizon: int = 25) -> npt.NDArray[np.float32]: ...

def read_pose_csv(path: str | Any, every: int = 1, raw_dim: int | None = None) -> npt.NDArray[np.float32]: ...
def forward_kinematics(frames: npt.ArrayLike, dataset: str, with_root: bool = False) -> npt.NDArray[np.float32]: ...
def skeleton(dataset: str) -> dict[str, Any]: ...
