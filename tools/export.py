"""Read and write convmotion weights files (format v1, docs/FORMAT.md).

    save(path, model, norm, cfg)     write format v1 (safetensors)
    load(path) -> (model, norm, cfg) read it back, checking every shape

CLI: convert a training checkpoint into a format-v1 file:

    tools/.venv/bin/python -m tools.export --checkpoint ckpt.pt --output model.safetensors

Training checkpoint layout (a dict written with torch.save, e.g. by tools/train.py):

    {
      "model":  ConvSeq2Seq.state_dict()   # keys long.conv1.weight ... decoder.fc2.bias
      "config": Config.to_json()           # JSON string (a dict is accepted too)
      "norm":   {"mean": [raw_dim], "std": [raw_dim], "dims_to_use": [D]}
                # torch tensors, numpy arrays or lists; std of unused dims = 1.0;
                # dims_to_use increasing integer indices into the raw vector
      ...                                  # any other keys (optimizer, step, ...) ignored
    }

Tensors/lists load with torch.load(weights_only=True); numpy arrays need a full
unpickle, which is attempted only as a fallback (checkpoints are trusted local files).

Format v1: all weights F32, norm.mean / norm.std F32 [raw_dim], norm.dims_to_use I64 [D],
__metadata__ = {"format": "convmotion", "format_version": "1", "config": <json>}; a positions
model's config also says "representation": "positions", its "joints", "units" and
"coordinates" (docs/FORMAT.md).
"""
from __future__ import annotations

import argparse
import json
import os
import struct
import sys

import numpy as np
import torch
from safetensors import safe_open
import safetensors.numpy

if not __package__:  # run as `python tools/export.py`, as weights/*provenance.json recorded it
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from tools.reference import Config, ConvSeq2Seq, Normalization

FORMAT = "convmotion"
FORMAT_VERSION = "1"
# docs/FORMAT.md: the config keys every format-v1 file holds (readers ignore others).
REQUIRED_CONFIG_KEYS = ("raw_dim", "input_dim", "seed_length", "long_frames", "window", "channels", "kernel",
                        "stride", "padding", "leaky_slope", "hidden", "decoder_hidden", "classes", "frame_ms",
                        "dataset")
# ... and, where "representation" is "positions", these (a file without "representation"
# holds angles).
REQUIRED_POSITIONS_KEYS = ("joints", "units", "coordinates")


def _np(x, dtype):
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    return np.ascontiguousarray(np.asarray(x, dtype=dtype))


def _check_norm(norm: Normalization, cfg: Config):
    if norm.mean.shape != (cfg.raw_dim,) or norm.std.shape != (cfg.raw_dim,):
        raise ValueError(f"norm.mean/std must be [{cfg.raw_dim}], got {norm.mean.shape}/{norm.std.shape}")
    d = norm.dims_to_use
    if d.shape != (cfg.input_dim,):
        raise ValueError(f"norm.dims_to_use must be [{cfg.input_dim}], got {d.shape}")
    if d.size and (d[0] < 0 or d[-1] >= cfg.raw_dim or np.any(np.diff(d) <= 0)):
        raise ValueError("norm.dims_to_use must be increasing indices in [0, raw_dim)")
    if not np.all(np.isfinite(norm.std)) or np.any(norm.std <= 0):
        raise ValueError("norm.std must be finite and positive")
    if not np.all(np.isfinite(norm.mean)):
        bad = int(np.flatnonzero(~np.isfinite(norm.mean))[0])
        raise ValueError(f"norm.mean[{bad}] is not finite ({norm.mean[bad]})")
    unused = np.setdiff1d(np.arange(cfg.raw_dim), d)
    off = unused[norm.std[unused] != 1.0]
    if off.size:
        raise ValueError(f"norm.std of unused dim {int(off[0])} is {norm.std[off[0]]}, docs/FORMAT.md stores 1.0")


def tensors_of(model: ConvSeq2Seq, norm: Normalization, cfg: Config) -> dict:
    """The format-v1 tensor dict (numpy arrays)."""
    _check_norm(norm, cfg)
    ref = ConvSeq2Seq(cfg).state_dict()
    sd = model.state_dict()
    if set(sd) != set(ref):
        raise ValueError(f"state_dict keys differ from format v1: {sorted(set(sd) ^ set(ref))}")
    out = {}
    for k, v in sd.items():
        if tuple(v.shape) != tuple(ref[k].shape):
            raise ValueError(f"{k}: shape {tuple(v.shape)} does not match config {tuple(ref[k].shape)}")
        out[k] = _np(v, "<f4")
        if not np.all(np.isfinite(out[k])):
            bad = int(np.flatnonzero(~np.isfinite(out[k]))[0])
            raise ValueError(f"{k}: element {bad} is not finite ({out[k].reshape(-1)[bad]})")
    out["norm.mean"] = _np(norm.mean, "<f4")
    out["norm.std"] = _np(norm.std, "<f4")
    out["norm.dims_to_use"] = _np(norm.dims_to_use, "<i8")
    return out


def serialize(tensors: dict, metadata: dict) -> bytes:
    """safetensors bytes with a deterministic header.

    The safetensors library writes `__metadata__` from a hash map, so its key order (and
    hence the file bytes) changes from run to run. We let the library serialize, then
    re-emit the same JSON header with the metadata keys sorted (padding with spaces to a
    multiple of 8, as the library does); tensor bytes and offsets are untouched.
    """
    raw = safetensors.numpy.save(tensors, metadata=metadata)
    n = struct.unpack("<Q", raw[:8])[0]
    hdr = json.loads(raw[8:8 + n])
    md = hdr.pop("__metadata__", None)
    out = {}
    if md is not None:
        out["__metadata__"] = {k: md[k] for k in sorted(md)}
    out.update(hdr)  # tensor entries keep the library's order
    h = json.dumps(out, separators=(",", ":"), ensure_ascii=False).encode("utf-8")
    h += b" " * (-len(h) % 8)
    return struct.pack("<Q", len(h)) + h + raw[8 + n:]


def save(path, model: ConvSeq2Seq, norm: Normalization, cfg: Config) -> None:
    """Checks, writes a temporary file beside `path`, reads it back with load(), then
    renames it into place: a failure leaves no file (and an existing one unchanged)."""
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "config": cfg.to_json()}
    data = serialize(tensors_of(model, norm, cfg), meta)
    path = os.fspath(path)
    tmp = f"{path}.tmp-{os.getpid()}"
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        load(tmp)  # self-check: what was written reads back
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def load(path):
    """-> (model [float32, eval mode], norm, cfg). Raises ValueError on any mismatch."""
    with safe_open(str(path), framework="np") as f:
        meta = f.metadata() or {}
        if meta.get("format") != FORMAT or meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{path}: not a convmotion format-v1 file (metadata {meta})")
        if "config" not in meta:
            raise ValueError(f"{path}: __metadata__ has no 'config'")
        try:
            d = json.loads(meta["config"])
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}: __metadata__.config is not valid JSON: {e}") from None
        if not isinstance(d, dict):
            raise ValueError(f"{path}: __metadata__.config must be a JSON object")
        missing = [k for k in REQUIRED_CONFIG_KEYS if k not in d]
        if d.get("representation", "angles") == "positions":
            missing += [k for k in REQUIRED_POSITIONS_KEYS if k not in d]
        if missing:  # as the C++ loader: no defaults for what docs/FORMAT.md requires
            raise ValueError(f"{path}: config is missing key '{missing[0]}'")
        try:
            cfg = Config.from_json(d)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{path}: config: {e}") from None
        t = {k: f.get_tensor(k) for k in f.keys()}
    for k in ("norm.mean", "norm.std"):
        if k not in t or t[k].dtype != np.float32:
            raise ValueError(f"{path}: {k} missing or not F32")
    if "norm.dims_to_use" not in t or t["norm.dims_to_use"].dtype != np.int64:
        raise ValueError(f"{path}: norm.dims_to_use missing or not I64")
    norm = Normalization(t.pop("norm.mean"), t.pop("norm.std"), t.pop("norm.dims_to_use"))
    _check_norm(norm, cfg)
    model = ConvSeq2Seq(cfg)
    ref = model.state_dict()
    missing = sorted(set(ref) - set(t))
    if missing:
        raise ValueError(f"{path}: tensors of format v1 missing: {missing}")
    # Extra tensors (a pose prior, tools/pose_prior.py) are the C++ loader's business, as there.
    t = {k: v for k, v in t.items() if k in ref}
    for k, v in t.items():
        if v.dtype != np.float32:
            raise ValueError(f"{path}: {k} is {v.dtype}, expected F32")
        if tuple(v.shape) != tuple(ref[k].shape):
            raise ValueError(f"{path}: {k} has shape {v.shape}, config needs {tuple(ref[k].shape)}")
    model.load_state_dict({k: torch.from_numpy(v.copy()) for k, v in t.items()}, strict=True)
    return model.eval(), norm, cfg


def load_checkpoint(path):
    """Training checkpoint (layout at the top of this file) -> (model, norm, cfg)."""
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a directory, not a checkpoint")
    if not os.path.exists(path):
        raise ValueError(f"{path}: no such file")
    with open(path, "rb") as f:
        head = f.read(16)
    if len(head) >= 9 and head[8:9] == b"{":
        raise ValueError(f"{path}: a safetensors file, not a training checkpoint (export reads train.py's .pt files)")
    try:
        ck = torch.load(path, map_location="cpu", weights_only=True)
    except Exception:  # e.g. numpy arrays inside "norm"
        try:
            ck = torch.load(path, map_location="cpu", weights_only=False)
        except Exception as e:
            raise ValueError(f"{path}: not a readable torch checkpoint ({type(e).__name__}: {e})") from None
    if not isinstance(ck, dict) or any(k not in ck for k in ("model", "config", "norm")):
        have = sorted(ck) if isinstance(ck, dict) else type(ck).__name__
        raise ValueError(f"{path}: a checkpoint needs the keys model, config and norm; it has {have}")
    cfg = ck["config"]
    cfg = Config.from_json(cfg) if isinstance(cfg, (str, bytes, dict)) else cfg
    n = ck["norm"]
    norm = Normalization(_np(n["mean"], np.float64), _np(n["std"], np.float64),
                         _np(n["dims_to_use"], np.int64))
    model = ConvSeq2Seq(cfg)
    try:
        model.load_state_dict(ck["model"], strict=True)
    except RuntimeError as e:
        first = str(e).strip().splitlines()
        raise ValueError(f"{path}: the weights do not fit the checkpoint's config: "
                         f"{' '.join(x.strip() for x in first[:3])}") from None
    return model.eval(), norm, cfg


def main(argv=None):
    ap = argparse.ArgumentParser(description="Training checkpoint -> convmotion format-v1 safetensors")
    ap.add_argument("--checkpoint", required=True, help="torch.save'd dict {model, config, norm}")
    ap.add_argument("--output", required=True, help="output .safetensors path")
    a = ap.parse_args(argv)
    folder = os.path.dirname(os.path.abspath(a.output))
    try:
        if os.path.isdir(a.output):
            raise ValueError(f"{a.output}: is a directory (give a file name)")
        if not os.path.isdir(folder):
            raise ValueError(f"{a.output}: folder {folder} does not exist")
        model, norm, cfg = load_checkpoint(a.checkpoint)  # its errors name the checkpoint
    except (ValueError, OSError) as e:
        print(f"export.py: {e}", file=sys.stderr)
        return 1
    try:
        save(a.output, model, norm, cfg)  # checked, written, read back, renamed into place
    except ValueError as e:  # what the checkpoint holds
        print(f"export.py: {a.checkpoint}: {e}", file=sys.stderr)
        return 1
    except OSError as e:  # writing the output
        print(f"export.py: {a.output}: {e.strerror or e}", file=sys.stderr)
        return 1
    n = sum(p.numel() for p in model.parameters())
    holds = (f"positions of {len(cfg.joints)} joints ({cfg.units}, {cfg.coordinates} coordinates)"
             if cfg.representation == "positions" else "angles")
    print(f"wrote {a.output}: {cfg.dataset}, {holds}, padding {cfg.padding}, D={cfg.input_dim}, "
          f"raw_dim={cfg.raw_dim}, {len(cfg.classes)} classes, {n} parameters")
    return 0


if __name__ == "__main__":
    sys.exit(main())
