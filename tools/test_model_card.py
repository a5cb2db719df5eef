"""model_card.py: a training stage is rebuilt from a run's own status.json and train.log."""
import json

import pytest

from tools import horizons as H
from tools import model_card


def test_stage_from_run_reconstructs_the_command_and_the_validation_history(tmp_path):
    args = {"data": "/work/shared/data/cmu_mocap", "out": "/runs/m", "iters": 6000, "batch": 16, "lr": 5e-05, "decay": 0.99,
            "decay_every": 10000, "eta": 0.95, "l2": 0.001, "l2_on": "all", "anneal": False, "ema": 0.0,
            "init_from": "weights/cmu.safetensors", "init": "pytorch", "adversarial": False, "adv_weight": 0.01,
            "cls_weight": 0.1, "raw_weight": 0.0, "mirror": True, "phases": 1, "seed": 6, "threads": 2,
            "log_every": 50, "val_every": 500, "val_windows": 64, "ckpt_minutes": 3.0, "resume": False, "bench": 0}
    (tmp_path / "train.log").write_text(
        f"[2026-12-15 16:28:14] start: {args!r}\n[2026-12-15 16:28:30] step 50/6000 ...\n"
        "[2026-12-15 17:01:02] done: step 6000\n")
    (tmp_path / "status.json").write_text(json.dumps({
        "step": 6000, "iters": 6000, "elapsed_s": 1980.0,
        "val_history": [{"step": 500, "val": 0.444190687, "per_ms": []}, {"step": 1000, "val": 0.43910594}]}))
    st = model_card.stage_from_run(str(tmp_path / "status.json"), str(tmp_path / "train.log"), "fine-tune", 1000,
                                   "81a2")
    assert st["command"] == ("tools/.venv/bin/python -m tools.train --no-adversarial --init-from "
                             "weights/cmu.safetensors --iters 6000 --l2-on all --cls-weight 0.1 --seed 6 --threads 2 "
                             "--val-every 500 --val-windows 64 --mirror --out /runs/m")
    assert (st["steps"], st["iters"], st["exported_step"], st["elapsed_h"]) == (6000, 6000, 1000, 0.55)
    assert (st["log_first"], st["log_last"]) == ("2026-12-15 16:28:14", "2026-12-15 17:01:02")
    assert st["val_history"] == [{"step": 500, "val": 0.4442}, {"step": 1000, "val": 0.4391}]
    assert st["mirror"] and st["init_from_sha256"] == "81a2" and st["val_windows"] == 64


def test_stage_from_run_keeps_every_changed_flag_and_the_old_l2_default(tmp_path):
    args = {"data": "/elsewhere", "out": "/runs/x", "iters": 20000, "batch": 32, "lr": 5e-05, "decay": 0.9,
            "decay_every": 5000, "eta": 0.9, "l2": 0.001, "anneal": True, "ema": 0.999, "adversarial": True,
            "adv_weight": 0.02, "cls_weight": 0.1, "seed": 0, "threads": 2, "val_every": 1000}
    (tmp_path / "train.log").write_text(f"[2026-12-12 07:14:30] start: {args!r}\n")
    (tmp_path / "status.json").write_text(json.dumps({"step": 10, "iters": 20000, "elapsed_s": 36.0}))
    st = model_card.stage_from_run(str(tmp_path / "status.json"), str(tmp_path / "train.log"), "t", 10)
    for flag in ("--adversarial", "--data /elsewhere", "--batch 32", "--decay 0.9", "--decay-every 5000",
                 "--eta 0.9", "--ema 0.999", "--adv-weight 0.02", "--anneal", "--l2-on all"):
        assert flag in st["command"], flag
    assert st["l2_on"] == "all" and st["steps"] == 10 and st["val_history"] == []


def test_stage_from_run_records_the_ema_figures_from_the_log_and_which_checkpoint_was_exported(tmp_path):
    args = {"out": "/runs/e", "iters": 1000, "ema": 0.999, "anneal": True, "adversarial": False, "seed": 3}
    (tmp_path / "train.log").write_text(
        f"[2026-12-17 23:29:50] start: {args!r}\n"
        "[2026-12-17 23:34:21] val step 500: walking_extra (64 windows) mean 0.3811 [0.222] (best) (8.9 s)\n"
        "[2026-12-17 23:34:30] val step 500: EMA(0.999) walking_extra (64 windows) mean 0.3759 [0.221] (best)\n"
        "[2026-12-17 23:38:21] val step 1000: walking_extra (64 windows) mean 0.3800 [0.222] (best) (8.9 s)\n")
    (tmp_path / "status.json").write_text(json.dumps({
        "step": 1000, "iters": 1000, "elapsed_s": 500.0,
        "val_history": [{"step": 500, "val": 0.3811}, {"step": 1000, "val": 0.38}]}))
    st = model_card.stage_from_run(str(tmp_path / "status.json"), str(tmp_path / "train.log"), "t", 500,
                                   exported="ema")
    assert st["val_history"] == [{"step": 500, "val": 0.3811, "ema": 0.3759}, {"step": 1000, "val": 0.38}]
    assert st["exported"] == "ema" and "--ema 0.999" in st["command"] and "--anneal" in st["command"]
    with pytest.raises(SystemExit, match="no EMA validation at step 1000"):  # no EMA figure to export there
        model_card.stage_from_run(str(tmp_path / "status.json"), str(tmp_path / "train.log"), "t", 1000,
                                  exported="ema")


def test_h36m_verdict_compares_the_mean_with_the_papers_mean_over_the_same_actions():
    acts = ["walking", "eating"]
    paper = model_card.paper_mean(acts)
    assert paper[0] == pytest.approx((0.33 + 0.22) / 2) and paper[4] is None  # no 560 ms figure
    ms = list(H.MS)

    def cells(vals):
        return {str(h): v for h, v in zip(ms, vals)}

    report = {"protocol": "h36m", H.JSON_KEY: ms, "average": {
        "actions": acts, "model": cells([0.27, 0.46, 0.60, 0.75, 0.9, 1.10]),
        "zero_velocity": cells([0.33, 0.58, 0.86, 1.00, 1.2, 1.35])}}
    r64 = {"average": {"model": cells([0.28, 0.45, 0.61, 0.73, 0.9, 1.08]),
                       "model_ci95": cells([0.02, 0.03, 0.05, 0.06, 0.07, 0.09])}}
    lines = model_card.verdict_h36m(report, r64).splitlines()
    assert lines[0].startswith("- 80 ms: 0.270, ABOVE the paper's 0.275") is False  # 0.27 < 0.275
    assert "at or below the paper's 0.275" in lines[0] and "below zero-velocity 0.330" in lines[0]
    # 400 ms: 0.75 against (0.73 + 0.71) / 2 = 0.72: above by 0.03, inside the 64-window half-width 0.06
    assert "ABOVE the paper's 0.720 by 0.030, inside the 95 % half-width 0.060" in lines[3]
    assert "64 windows: 0.730 ± 0.060" in lines[3]
    assert len(lines) == 6 and "560 ms: 0.900, below zero-velocity" in lines[4]


def test_positions_card_names_the_frames_and_gives_each_protocols_verdicts(tmp_path):
    """A positions model's card (model_card.py positions_card): its 22 joints, mm, root; per
    protocol, 256 first, every action's rows with intervals and the verdicts against
    zero-velocity and, for 256, the issue's target; the one action above zero-velocity is named."""
    import os
    weights = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                           "tests", "fixtures", "eval", "h36m_xyz_small.safetensors")
    ms = list(H.MS)

    def cells(vals):
        return {str(h): v for h, v in zip(ms, vals)}

    def report(protocol, windows, eating_model):
        zero = cells([20.0, 40.0, 70.0, 80.0, 100.0, 130.0])
        entry = lambda model: {"model_mpjpe": cells(model), "zero_velocity_mpjpe": zero,  # noqa: E731
                               "model_mpjpe_ci95": cells([0.5] * 6) if windows > 8 else None}
        acts = {"walking": entry([10.0, 30.0, 60.0, 70.0, 90.0, 120.0]), "eating": entry(eating_model),
                "directions": "absent"}
        for a in acts.values():
            if isinstance(a, dict) and a["model_mpjpe_ci95"] is None:
                del a["model_mpjpe_ci95"]
        mean = [(a + b) / 2 for a, b in zip([10.0, 30.0, 60.0, 70.0, 90.0, 120.0], eating_model)]
        return {"protocol": "h36m", "window_protocol": protocol, "windows": windows, H.JSON_KEY: ms,
                "actions": acts, "absent_files": {"directions": "/d/S5/directions_1.txt.gz"},
                "average": {"actions": ["walking", "eating"], "model_mpjpe": cells(mean), "zero_velocity_mpjpe": zero,
                            "top1": 0.5},
                "published": []}

    paths = []
    for p, w, eating in (("srnn", 8, [25.0, 35.0, 60.0, 70.0, 90.0, 120.0]),
                         ("256", 256, [15.0, 30.0, 60.0, 70.0, 90.0, 120.0])):
        paths.append(str(tmp_path / f"{p}.json"))
        with open(paths[-1], "w") as f:
            json.dump(report(p, w, eating), f)
    prov = tmp_path / "prov.json"
    prov.write_text(json.dumps({"stages": [{
        "title": "positions", "command": "tools/.venv/bin/python -m tools.train --dataset h36m --representation xyz",
        "iters": 8000, "steps": 8000, "exported_step": 7500, "elapsed_h": 6.0, "log_first": "a", "log_last": "b",
        "val_windows": 64, "cls_weight": 0.1, "exported": "ema",
        "val_history": [{"step": 7500, "val": 55.5, "ema": 54.4}]}]}))
    out = tmp_path / "card.md"
    model_card.main(["--weights", weights, "--provenance", str(prov), "--positions", paths[0],
                     "--positions", paths[1], "--out", str(out)])
    card = out.read_text()
    assert "x, y, z of 22 joints (RightLeg, RightFoot," in card and "`units` mm, `coordinates` root" in card
    assert card.index("256 windows (HisRepItself, siMLPe)") < card.index("the 8 SRNN windows (LTD)")
    assert "| **walking** model | 10.0 ± 0.5 | 30.0 ± 0.5 |" in card
    assert "| **directions** | not evaluable: no `directions_1.txt.gz` for subject 5 |" in card
    assert "- Mean over the 2 evaluable actions: below zero-velocity at every horizon." in card
    assert "- Per action at 80-400 ms: NOT below zero-velocity in eating (80 ms: 25.00 against 20.00)." in card
    assert "80 ms 12.5 (at or below 16.6)" in card and "1000 ms 120.0 (at or below 124.2)" in card
    assert "python -m tools.eval_fixture positions --model weights/h36m_xyz_small.safetensors" in card
    assert "| 7,500 | 55.50 | 54.40 |" in card  # a positions run's validation in mm
    # The stages are read from a temporary file (scripts/reship.sh) but named where they ship.
    assert "kept in `weights/h36m_xyz_small.provenance.json`" in card and str(prov) not in card


def test_a_positions_model_card_needs_its_evaluations():
    import os
    weights = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                           "tests", "fixtures", "eval", "h36m_xyz_small.safetensors")
    with pytest.raises(SystemExit):
        model_card.main(["--weights", weights, "--provenance", "p.json"])


def test_stage_of_a_positions_run_keeps_its_representation(tmp_path):
    args = {"dataset": "h36m", "representation": "xyz", "out": "/runs/x", "iters": 8000, "adversarial": False,
            "lr": 0.00015, "anneal": True}
    (tmp_path / "train.log").write_text(f"[2026-12-22 01:28:13] start: {args!r}\n")
    (tmp_path / "status.json").write_text(json.dumps({"step": 10, "iters": 8000, "elapsed_s": 36.0}))
    st = model_card.stage_from_run(str(tmp_path / "status.json"), str(tmp_path / "train.log"), "t", 10)
    assert st["command"].startswith("tools/.venv/bin/python -m tools.train --dataset h36m --representation xyz "
                                    "--no-adversarial --iters 8000 --lr 0.00015")


def test_positions_verdict_says_whether_a_gap_to_the_target_is_inside_the_interval():
    """Above the 256-window target: the gap and whether the mean's 95 % half-width covers it."""
    ms = [str(h) for h in H.MS]
    model = dict(zip(ms, [17.6, 33.8, 59.9, 70.2, 86.9, 119.3]))
    ci = dict(zip(ms, [0.5, 0.9, 1.5, 1.7, 2.0, 2.4]))
    zero = dict(zip(ms, [24.3, 45.3, 77.5, 89.7, 108.7, 137.1]))
    r = {"window_protocol": "256", H.JSON_KEY: list(H.MS),
         "actions": {"walking": {"model_mpjpe": model, "zero_velocity_mpjpe": zero}},
         "average": {"actions": ["walking"], "model_mpjpe": model, "zero_velocity_mpjpe": zero,
                     "model_mpjpe_ci95": ci}}
    text = model_card.positions_verdict(r)
    assert "80 ms 17.6 (ABOVE 16.6 by 1.0, OUTSIDE the 95 % half-width 0.5)" in text
    assert "160 ms 33.8 (ABOVE 33.3 by 0.5, inside the 95 % half-width 0.9)" in text
    assert "320 ms 59.9 (at or below 61.4)" in text
