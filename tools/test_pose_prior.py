"""tools/pose_prior.py: the pose covariance added to a weights file.

Run: tools/.venv/bin/python -m pytest tools/test_pose_prior.py -q   (not part of CI)
"""
import os

import numpy as np
import pytest
import torch
from safetensors import safe_open

from tools import export, pose_prior
from tools.reference import Config, ConvSeq2Seq, Normalization

ACTIONS = ["running", "walking"]


def make_dataset(root, rng):
    """Two CMU-layout training files per action (117 values a frame); -> every raw frame."""
    frames = []
    for a in ACTIONS:
        os.makedirs(os.path.join(root, "train", a))
        for k in (1, 2):
            raw = rng.normal(size=(40 + 7 * k, 117)) * 0.3
            raw[:, 9] = 0.5  # a dim that never moves
            raw[:, 12] = raw[:, 11] * 0.8 + 0.1 * raw[:, 12]  # two that move together
            np.savetxt(os.path.join(root, "train", a, f"{a}_{k}.txt"), raw, delimiter=",", fmt="%.8f")
            frames.append(np.loadtxt(os.path.join(root, "train", a, f"{a}_{k}.txt"), delimiter=","))
    return np.concatenate(frames)


def make_model(path, frames):
    norm = Normalization.from_frames(frames)
    cfg = Config(raw_dim=117, input_dim=len(norm.dims_to_use), padding="valid", channels=(4, 8, 8), hidden=16,
                 decoder_hidden=12, classes=ACTIONS, dataset="cmu")
    torch.manual_seed(0)
    export.save(path, ConvSeq2Seq(cfg), norm, cfg)


def test_the_covariance_of_the_training_frames_is_added_and_the_rest_kept(tmp_path):
    frames = make_dataset(str(tmp_path / "data"), np.random.default_rng(1))
    src, out = str(tmp_path / "m.safetensors"), str(tmp_path / "p.safetensors")
    make_model(src, frames)
    assert pose_prior.main(["--weights", src, "--data", str(tmp_path / "data"), "--output", out]) == 0
    with safe_open(src, framework="np") as a, safe_open(out, framework="np") as b:
        assert set(b.keys()) == set(a.keys()) | {pose_prior.TENSOR}
        assert b.metadata() == a.metadata()
        for k in a.keys():
            np.testing.assert_array_equal(b.get_tensor(k), a.get_tensor(k))
        cov = b.get_tensor(pose_prior.TENSOR)
    assert cov.dtype == np.float32 and cov.shape == (117, 117)
    np.testing.assert_array_equal(cov, cov.T)
    np.testing.assert_allclose(cov, np.cov(frames, rowvar=False, ddof=0), rtol=1e-5, atol=1e-7)
    assert cov[9, 9] == 0 and cov[11, 12] > 0.5 * np.sqrt(cov[11, 11] * cov[12, 12])
    export.load(out)  # the Python loader reads it too (the extra tensor is ignored)


def test_walking_extra_adds_its_frames_about_the_files_mean(tmp_path):
    frames = make_dataset(str(tmp_path / "data"), np.random.default_rng(1))
    walk = np.random.default_rng(2).normal(size=(30, 117)) * 0.2 + 0.4
    os.makedirs(tmp_path / "data" / "train" / "walking_extra")
    np.savetxt(tmp_path / "data" / "train" / "walking_extra" / "walking_1.txt", walk, delimiter=",", fmt="%.8f")
    walk = np.loadtxt(tmp_path / "data" / "train" / "walking_extra" / "walking_1.txt", delimiter=",")
    src, out = str(tmp_path / "m.safetensors"), str(tmp_path / "p.safetensors")
    make_model(src, frames)  # the statistics: without walking_extra, as train.py's
    args = ["--weights", src, "--data", str(tmp_path / "data"), "--output", out, "--extra-walking"]
    assert pose_prior.main(args) == 0
    with safe_open(out, framework="np") as f:
        cov, mean = f.get_tensor(pose_prior.TENSOR), f.get_tensor("norm.mean").astype(np.float64)
    every = np.concatenate([frames, walk]) - mean
    np.testing.assert_allclose(cov, every.T @ every / len(every), rtol=1e-5, atol=1e-7)


def test_data_that_did_not_make_the_statistics_is_refused(tmp_path, capsys):
    frames = make_dataset(str(tmp_path / "data"), np.random.default_rng(1))
    src = str(tmp_path / "m.safetensors")
    make_model(src, frames + 0.01)
    out = str(tmp_path / "p.safetensors")
    assert pose_prior.main(["--weights", src, "--data", str(tmp_path / "data"), "--output", out]) == 1
    assert "not the data the model was trained on" in capsys.readouterr().err
    assert not os.path.exists(out)


def test_a_missing_dataset_is_one_line(tmp_path, capsys):
    frames = make_dataset(str(tmp_path / "data"), np.random.default_rng(1))
    src = str(tmp_path / "m.safetensors")
    make_model(src, frames)
    assert pose_prior.main(["--weights", src, "--data", str(tmp_path / "nowhere"), "--output", src + ".x"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("pose_prior: ") and err.count("\n") == 1


if __name__ == "__main__":
    raise SystemExit(pytest.main([__file__, "-q"]))
