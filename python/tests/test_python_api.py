"""What a Python user reaches for besides forecasting: the shipped model by name, Python's
conventions (paths, ValueError, signatures, pickling, repr), the training-range warning,
positions in and out, the dataset layouts, the evaluation against `motionpred eval`, the
picture, and Ray Data (a local cluster).

motionpred: $CONVMOTION_MOTIONPRED, as test_convmotion.py finds it.
"""
from __future__ import annotations

import gzip
import inspect
import json
import os
import pathlib
import pickle
import subprocess
import sys
import warnings

import numpy as np
import pytest

import convmotion
import convmotion.datasets
import convmotion.eval
import convmotion.models

from test_convmotion import MODEL, REPO, SAMPLE, corpus, motionpred

H36M_MODEL = os.path.join(REPO, "weights", "h36m.safetensors")
H36M_XYZ_MODEL = os.path.join(REPO, "weights", "h36m-xyz.safetensors")


@pytest.fixture(scope="module")
def model():
    return convmotion.Model.load("cmu")


@pytest.fixture(scope="module")
def frames():
    return convmotion.read_pose_csv(SAMPLE, every=2)


def need_motionpred() -> str:
    mp = motionpred()
    if mp is None:
        pytest.skip("no motionpred build (set CONVMOTION_MOTIONPRED)")
    return mp


# ---------------------------------------------------------------------------- the shipped models

def test_the_cmu_model_ships_inside_the_package_and_is_the_repositorys(model):
    p = convmotion.models.path("cmu")
    assert os.path.dirname(p) == os.path.dirname(convmotion.models.__file__)
    assert open(p, "rb").read() == open(MODEL, "rb").read()
    assert model.path == p and model.parameter_count == 3_373_390
    assert "cmu" in convmotion.models.available()
    cov = model.pose_covariance  # the tracker fit's prior (docs/FORMAT.md)
    assert cov.dtype == np.float32 and cov.shape == (117, 117) and np.array_equal(cov, cov.T)
    assert (np.diag(cov) >= 0).all() and np.diag(cov)[6:].max() > 0


def test_the_h36m_model_is_not_shipped_and_says_its_licence_where_it_is_loaded(monkeypatch):
    monkeypatch.delenv("CONVMOTION_H36M_MODEL", raising=False)
    with pytest.raises(convmotion.Error, match="research use only.*weights/h36m.safetensors"):
        convmotion.models.path("h36m")
    with pytest.raises(convmotion.Error, match="no model of that name"):
        convmotion.models.path("cmu2")
    convmotion._research_warned.clear()
    with pytest.warns(convmotion.ResearchLicenceWarning, match="academic research only"):
        m = convmotion.Model.load(pathlib.Path(H36M_MODEL))
    assert m.dataset == "h36m" and m.raw_dim == 99
    monkeypatch.setenv("CONVMOTION_H36M_MODEL", H36M_MODEL)
    assert convmotion.models.path("h36m") == H36M_MODEL
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # once per file, not on every load
        assert convmotion.Model.load("h36m").path == H36M_MODEL


def test_the_h36m_positions_model_is_found_by_name_where_its_variable_names_it(monkeypatch):
    monkeypatch.delenv("CONVMOTION_H36M_XYZ_MODEL", raising=False)
    with pytest.raises(convmotion.Error, match="'h36m-xyz': not in the wheel.*research use only.*"
                                               "CONVMOTION_H36M_XYZ_MODEL is not set.*weights/h36m-xyz.safetensors"):
        convmotion.models.path("h36m-xyz")
    monkeypatch.setenv("CONVMOTION_H36M_XYZ_MODEL", "/no/such/file.safetensors")
    with pytest.raises(convmotion.Error, match="CONVMOTION_H36M_XYZ_MODEL=/no/such/file.safetensors is no file"):
        convmotion.Model.load("h36m-xyz")
    monkeypatch.setenv("CONVMOTION_H36M_XYZ_MODEL", H36M_XYZ_MODEL)
    assert "h36m-xyz" in convmotion.models.available()
    convmotion._research_warned.clear()
    with pytest.warns(convmotion.ResearchLicenceWarning, match="academic research only"):
        m = convmotion.Model.load("h36m-xyz")
    assert m.path == H36M_XYZ_MODEL and m.representation == "positions" and m.raw_dim == 66


# ---------------------------------------------------------------------------- conventions

def test_paths_may_be_pathlike_and_errors_are_value_errors(tmp_path, model):
    assert issubclass(convmotion.Error, ValueError)
    assert convmotion.Model.load(pathlib.Path(MODEL)).config == model.config
    np.testing.assert_array_equal(convmotion.read_pose_csv(pathlib.Path(SAMPLE)), convmotion.read_pose_csv(SAMPLE))
    with pytest.raises(ValueError, match="missing.safetensors"):
        convmotion.Model.load(tmp_path / "missing.safetensors")
    with pytest.raises(convmotion.Error, match="int is not a path"):
        convmotion.Model.load(3)
    with pytest.raises(TypeError, match="Model.load"):
        convmotion.Model()


def public_callables():
    for mod in (convmotion, convmotion.models, convmotion.datasets, convmotion.eval):
        for name in getattr(mod, "__all__", None) or [n for n in vars(mod) if not n.startswith("_")]:
            obj = getattr(mod, name)
            if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__.startswith("convmotion") \
                    and obj is not convmotion.Error:
                yield f"{mod.__name__}.{name}", obj
                if inspect.isclass(obj):
                    for attr, member in vars(obj).items():
                        if not attr.startswith("_") and (inspect.isfunction(member) or isinstance(
                                member, (property, classmethod, staticmethod))):
                            yield f"{mod.__name__}.{name}.{attr}", getattr(obj, attr)


def test_every_public_name_has_a_docstring_and_a_signature():
    seen = 0
    for name, obj in public_callables():
        assert inspect.getdoc(obj), f"{name} has no docstring"
        if callable(obj) and not isinstance(obj, property) and not (inspect.isclass(obj) and issubclass(
                obj, BaseException)):
            inspect.signature(obj)  # raises for a compiled function without one
        seen += 1
    assert seen > 40
    assert "path" in inspect.signature(convmotion.Model.load).parameters
    assert inspect.signature(convmotion.StreamingForecaster.push).parameters.keys() == {"self", "frame"}


def test_a_forecaster_takes_any_batch_size_by_default(model, frames):
    seeds = np.stack([frames[s:s + 50] for s in range(0, 100, 5)])  # 20 seeds
    f = convmotion.Forecaster(model)
    assert (f.max_batch, f.threads) == (convmotion.DEFAULT_MAX_BATCH, convmotion.DEFAULT_THREADS)
    out = f.forecast(seeds, 10)
    assert out.shape == (20, 10, 117)
    for k in (0, 7, 19):
        np.testing.assert_array_equal(out[k], f.forecast(seeds[k], 10))
    np.testing.assert_array_equal(convmotion.Forecaster(model, max_batch=1).classify(seeds), f.classify(seeds))


def test_a_model_pickles_by_name_or_path_and_checks_the_file(tmp_path, model):
    back = pickle.loads(pickle.dumps(model))
    assert back.path == model.path and back.config == model.config
    copy = tmp_path / "m.safetensors"
    copy.write_bytes(open(MODEL, "rb").read())
    blob = pickle.dumps(convmotion.Model.load(copy))
    assert pickle.loads(blob).path == str(copy)
    copy.write_bytes(open(os.path.join(REPO, "tests", "fixtures", "same_odd.safetensors"), "rb").read())
    with pytest.raises(convmotion.Error, match="not the model that was pickled"):
        pickle.loads(blob)


def test_reprs_say_what_a_thing_is(model):
    r = repr(model)
    assert "'cmu'" in r and "117 values a frame" in r and "3,373,390 parameters" in r
    assert "max_batch 8, threads 1" in repr(convmotion.Forecaster(model))
    s = convmotion.StreamingForecaster(model)
    assert "0 frames pushed" in repr(s)
    assert "0 frames solved" in repr(convmotion.PositionsSolver(model))


# ---------------------------------------------------------------------------- the training range

def test_a_forecast_that_leaves_the_training_range_warns_and_a_good_one_does_not(model, frames):
    seed = frames[100:150]
    f = convmotion.Forecaster(model)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        good = f.forecast(seed, 25)
    assert model.left_training_range(good) is None
    with pytest.warns(convmotion.TrainingRangeWarning, match=r"leaves the training data's range at frame \d+ of 25"):
        bad = f.forecast(seed * 1000, 25)
    assert model.left_training_range(bad) is not None
    with pytest.warns(convmotion.TrainingRangeWarning, match="sequence 1: "):
        f.forecast(np.stack([seed, seed * 1000]), 5)
    s = convmotion.StreamingForecaster(model)
    for row in seed * 1000:
        s.push(row)
    with pytest.warns(convmotion.TrainingRangeWarning):
        s.forecast(5)
    extent = model.normalized_extent(bad)
    assert extent.shape == (25,) and float(extent.max()) > convmotion.DIVERGENCE_THRESHOLD


def test_batch_warns_for_each_file_out_of_range_and_counts_them(tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    full = np.loadtxt(SAMPLE, delimiter=",", dtype=np.float32)
    np.savetxt(src / "fine.txt", full[:150], delimiter=",", fmt="%.9g")
    np.savetxt(src / "huge.txt", full[:150] * 1000, delimiter=",", fmt="%.9g")
    r = subprocess.run([sys.executable, "-m", "convmotion.batch", "--model", MODEL, "--input", str(src), "--output",
                        str(tmp_path / "out"), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "warning: huge.forecast.csv: the forecast leaves the training data's range at frame" in r.stderr
    assert "fine.forecast.csv" not in r.stderr
    assert "2 forecast, 0 failed, 0 skipped" in r.stderr and "; 1 left the training range" in r.stderr


# ---------------------------------------------------------------------------- positions

def test_positions_in_and_out_equal_motionpred_predict(tmp_path, model, frames):
    mp = need_motionpred()
    positions = convmotion.world_positions(model, frames[:120])  # (120, 38, 3) mm
    pos_file = tmp_path / "tracker.csv"
    pos_file.write_text(convmotion.format_pose_csv(positions.reshape(120, -1)))
    out = tmp_path / "cli.csv"
    subprocess.run([mp, "predict", "-m", MODEL, "-i", str(pos_file), "-o", str(out), "--input-format", "positions",
                    "--output-format", "positions", "-H", "25", "-q"], check=True)
    cli = np.loadtxt(out, delimiter=",", dtype=np.float32, skiprows=1).reshape(25, 38, 3)
    got = convmotion.Forecaster(model).forecast_positions(convmotion.read_pose_csv(pos_file), 25)
    np.testing.assert_array_equal(got, cli)
    # Raw in, positions out: the forecast continues in the seed's world frame.
    out2 = tmp_path / "cli_raw.csv"
    subprocess.run([mp, "predict", "-m", MODEL, "-i", SAMPLE, "--every", "2", "-o", str(out2), "--output-format",
                    "positions", "-H", "25", "-q"], check=True)
    seed = frames[-50:]
    future = convmotion.Forecaster(model).forecast(seed, 25)
    np.testing.assert_array_equal(convmotion.world_positions(model, future, seed=seed),
                                  np.loadtxt(out2, delimiter=",", dtype=np.float32, skiprows=1).reshape(25, 38, 3))


def test_the_positions_solver_carries_its_state_and_names_a_bad_frame(model, frames):
    positions = convmotion.world_positions(model, frames[:40])
    whole, fit, _, _ = convmotion.PositionsSolver(model).solve(positions, with_roots=True)
    parts = convmotion.PositionsSolver(model)
    halves = np.concatenate([parts.solve(positions[:15]), parts.solve(positions[15:].reshape(25, -1))])
    np.testing.assert_array_equal(halves, whole)
    assert parts.frames_solved == 40
    # The solved poses put the joints where they were given, as near as the solver says (fit, mm).
    off = np.linalg.norm(convmotion.world_positions(model, whole) - positions, axis=2).max(axis=1)
    assert (off <= fit + 0.01).all() and float(np.median(fit)) < 5.0, (off, fit)
    broken = positions.copy()
    broken[3, 5] += 5000.0  # a bone ten times its length
    with pytest.raises(convmotion.Error, match="positions: .*frame 3"):
        parts.solve(broken)
    assert parts.frames_solved == 40
    with pytest.raises(convmotion.Error, match=r"shape \(4, 5\)"):
        parts.solve(np.zeros((4, 5)))


def test_forward_kinematics_with_the_root_adds_the_root_position(frames):
    plain = convmotion.forward_kinematics(frames[:3], "cmu")
    rooted = convmotion.forward_kinematics(frames[:3], "cmu", with_root=True)
    np.testing.assert_allclose(rooted - plain, np.broadcast_to(frames[:3, None, 0:3], plain.shape), atol=1e-3)


# ---------------------------------------------------------------------------- datasets

def test_the_dataset_reader_lists_both_layouts(tmp_path):
    full = np.loadtxt(SAMPLE, delimiter=",", dtype=np.float32)
    cmu = tmp_path / "cmu"
    for split, action, take in (("test", "walking", 1), ("test", "walking", 2), ("train", "running", 4)):
        (cmu / split / action).mkdir(parents=True, exist_ok=True)
        np.savetxt(cmu / split / action / f"{action}_{take}.txt", full[:60], delimiter=",", fmt="%.9g")
    (cmu / "test" / "walking" / "notes.md").write_text("not a recording\n")
    assert convmotion.datasets.layout(cmu) == "cmu"
    recs = convmotion.datasets.recordings(cmu, split="test")
    assert [(r.action, r.take, r.split) for r in recs] == [("walking", 1, "test"), ("walking", 2, "test")]
    assert recs[0].read().shape == (30, 117)
    assert len(convmotion.datasets.recordings(cmu)) == 3
    h36m = tmp_path / "h36m"  # made-up numbers in the Human3.6M layout, not its data
    for subject, name in (("S5", "walking_1.txt.gz"), ("S5", "eating_2.txt"), ("S11", "walking_1.txt")):
        (h36m / subject).mkdir(parents=True, exist_ok=True)
        text = "\n".join(",".join(["0.5"] * 99) for _ in range(8)) + "\n"
        if name.endswith(".gz"):
            with gzip.open(h36m / subject / name, "wt") as f:
                f.write(text)
        else:
            (h36m / subject / name).write_text(text)
    assert convmotion.datasets.layout(h36m) == "h36m"
    recs = convmotion.datasets.recordings(h36m, subjects=["S5"])
    assert [(r.subject, r.action, r.take) for r in recs] == [("S5", "eating", 2), ("S5", "walking", 1)]
    got = dict(((r.subject, r.action), f.shape) for r, f in convmotion.datasets.read_dataset(h36m))
    assert got[("S5", "walking")] == (4, 99) and got[("S11", "walking")] == (4, 99)
    with pytest.raises(convmotion.Error, match="neither dataset layout"):
        convmotion.datasets.layout(tmp_path / "cmu" / "test")


# ---------------------------------------------------------------------------- evaluation

def assert_json_close(a, b, where="report"):
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            assert_json_close(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_json_close(x, y, f"{where}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert abs(a - b) <= 1e-6, (where, a, b)
    else:
        assert a == b, (where, a, b)


def test_eval_equals_motionpred_eval_json(tmp_path, model):
    mp = need_motionpred()
    data = tmp_path / "data"
    (data / "test" / "walking").mkdir(parents=True)
    full = np.loadtxt(SAMPLE, delimiter=",", dtype=np.float32)
    np.savetxt(data / "test" / "walking" / "walking_1.txt", full, delimiter=",", fmt="%.9g")
    py = convmotion.eval.evaluate(model, data, windows=10, from_positions=True)
    cli = json.loads(subprocess.run([mp, "eval", "-m", model.path, "-d", str(data), "--windows", "10",
                                     "--from-positions", "--json"], check=True, capture_output=True,
                                    text=True).stdout)
    assert_json_close(py, cli)
    assert py["actions"]["walking"]["model"]["80"] > 0 and py["actions"]["basketball"] == "absent"
    with pytest.raises(convmotion.Error, match="protocol 'x'"):
        convmotion.eval.evaluate(model, data, protocol="x")
    with pytest.raises(convmotion.Error, match="nowhere"):
        convmotion.eval.evaluate(model, tmp_path / "nowhere")


H36M_DATA = os.path.join(REPO, "..", "shared", "data", "h36m")


@pytest.mark.skipif(not os.path.isdir(H36M_DATA), reason="Human3.6M is not beside the checkout")
def test_eval_runs_the_fields_position_protocols_as_motionpred_does():
    mp = need_motionpred()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", convmotion.ResearchLicenceWarning)  # its own test pins it
        h36m = convmotion.Model.load(H36M_MODEL)
    py = convmotion.eval.evaluate(h36m, H36M_DATA, windows="srnn", metric="mpjpe")
    cli = json.loads(subprocess.run([mp, "eval", "-m", H36M_MODEL, "-d", H36M_DATA, "--windows", "srnn",
                                     "--metric", "mpjpe", "--json"], check=True, capture_output=True,
                                    text=True).stdout)
    assert_json_close(py, cli)
    assert py["window_protocol"] == "srnn" and len(py["actions"]["walking"]["starts"]) == 8
    with pytest.raises(convmotion.Error, match="windows 'seven'"):
        convmotion.eval.evaluate(h36m, H36M_DATA, windows="seven")
    with pytest.raises(convmotion.Error, match="metric 'mae'"):
        convmotion.eval.evaluate(h36m, H36M_DATA, metric="mae")


# ---------------------------------------------------------------------------- the picture

def test_the_forecast_figure_draws_seed_and_forecast_frames(tmp_path, model, frames):
    pytest.importorskip("matplotlib")
    import convmotion.plot

    seed = frames[100:150]
    future = convmotion.Forecaster(model).forecast(seed, 25)
    fig = convmotion.plot.forecast_figure(model, seed, future, truth=frames[150:175], title="walking")
    assert len(fig.axes) == 3 + 6
    assert fig.axes[3].get_title() == "+40 ms" and fig.axes[-1].get_title() == "+1000 ms"
    fig.savefig(tmp_path / "f.png", dpi=50)
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------------- Ray Data

@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    ray.data.DataContext.get_current().enable_progress_bars = False
    yield ray
    ray.shutdown()


def test_the_forecast_class_runs_in_a_users_map_batches_over_arrays(ray_cluster, model, frames):
    import convmotion.ray as cr

    ray = ray_cluster
    seeds = np.stack([frames[s:s + 50] for s in range(0, 120, 10)])  # 12 seeds
    ds = ray.data.from_items([{"id": k, "seed": seeds[k]} for k in range(len(seeds))])
    out = ds.map_batches(cr.Forecast, fn_constructor_kwargs={"model": model, "horizon": 10, "column": "seed"},
                         batch_size=4, batch_format="numpy", compute=ray.data.ActorPoolStrategy(size=1))
    rows = sorted(out.take_all(), key=lambda r: r["id"])
    want = convmotion.Forecaster(model).forecast(seeds, 10)
    assert [r["id"] for r in rows] == list(range(12))
    for k, r in enumerate(rows):
        np.testing.assert_array_equal(r["forecast"], want[k])
        assert r["left_range_at"] == -1
    # A closure over a loaded Model travels to the workers (pickled by name, checked by SHA-256).
    f = convmotion.Forecaster(model)
    got = ds.map_batches(lambda b: {"id": b["id"], "first": f.forecast(b["seed"], 1)[:, 0, :]},
                         batch_format="numpy").take_all()
    for r in got:
        np.testing.assert_array_equal(r["first"], want[r["id"]][0])


def test_read_poses_reads_files_and_keeps_a_bad_one_by_name_then_parquet(ray_cluster, tmp_path, model, frames):
    import convmotion.ray as cr

    ray = ray_cluster
    src = corpus(tmp_path, frames)
    ds = cr.read_poses(str(src), every=2, raw_dim=117, on_error="keep")
    ds = ds.map_batches(cr.Forecast, fn_constructor_kwargs={"model": "cmu", "horizon": 25}, batch_size=2,
                        batch_format="numpy", compute=ray.data.ActorPoolStrategy(min_size=1, max_size=2))
    ds.select_columns(["path", "forecast", "left_range_at", "error"]).write_parquet(str(tmp_path / "pq"))
    table = ray.data.read_parquet(str(tmp_path / "pq")).take_all()
    by_name = {os.path.relpath(r["path"], src): r for r in table}
    assert sorted(by_name) == ["broken.txt", "c.txt.gz", os.path.join("walk", "a.txt"), os.path.join("walk", "b.csv")]
    assert "broken.txt:2:5: field 3: 'oops' is not a number" in by_name["broken.txt"]["error"]
    a = convmotion.read_pose_csv(src / "walk" / "a.txt", every=2)
    np.testing.assert_array_equal(np.asarray(by_name[os.path.join("walk", "a.txt")]["forecast"], np.float32),
                                  convmotion.Forecaster(model).forecast(a, 25))
    with pytest.raises(Exception, match="oops"):
        cr.read_poses(str(src / "broken.txt"), raw_dim=117).take_all()


def test_batch_on_ray_writes_what_the_local_run_writes_with_no_error_or_deprecation_lines(ray_cluster, tmp_path,
                                                                                         frames, capfd):
    from convmotion import batch

    src, out, local = corpus(tmp_path, frames), tmp_path / "out", tmp_path / "local"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = batch.main(["--model", MODEL, "--input", str(src), "--output", str(out), "--every", "2", "--ray", "auto",
                           "--batch", "2", "--quiet"])
    err = capfd.readouterr().err
    assert code == 1, err
    assert "3 forecast, 1 failed, 0 skipped" in err and "failed: broken.txt" in err, err
    ours = [ln for ln in err.splitlines() if "ERROR" in ln or "deprecat" in ln.lower()]
    ours += [str(w.message) for w in caught if issubclass(w.category, (DeprecationWarning, FutureWarning))
             and "ray" not in w.filename.split(os.sep)]
    assert not ours, ours
    assert batch.main(["--model", MODEL, "--input", str(src), "--output", str(local), "--every", "2", "--quiet"]) == 1
    for rel in ("c.txt.forecast.csv", os.path.join("walk", "a.forecast.csv"), os.path.join("walk", "b.forecast.csv")):
        assert (out / rel).read_bytes() == (local / rel).read_bytes()
    assert not (out / "broken.forecast.csv").exists()
