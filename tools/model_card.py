"""Write weights/README.md, the shipped model's card, from measured files only.

    build/motionpred eval -m weights/cmu.safetensors -d ../shared/data/cmu_mocap --json > /tmp/eval8.json
    build/motionpred eval -m weights/cmu.safetensors -d ../shared/data/cmu_mocap --windows 64 --json > /tmp/eval64.json
    python3 -m tools.model_card --weights weights/cmu.safetensors --eval /tmp/eval8.json \
        --eval64 /tmp/eval64.json --provenance weights/provenance.json

Every figure in the card comes from those files (the eval JSON is what `motionpred eval`
prints; weights/provenance.json lists the training stages); nothing is typed in by hand.
A stage is made from a train.py run's own files:

    python3 -m tools.model_card stage --status RUN/status.json --log RUN/train.log \
        --title "..." --exported-step N [--exported best|ema] [--init-sha256 SHA] > stage.json

Standard library only.
"""
from __future__ import annotations

import argparse
import ast
import hashlib
import json
import os
import platform
import re
import subprocess
import sys

from tools import horizons as H

PAPER = {  # docs/EVALUATION.md, "Ours" (ConvSeq2Seq), Euler error
    "basketball": [0.37, 0.62, 1.07, 1.18, None, 1.95],
    "basketball_signal": [0.32, 0.59, 1.04, 1.24, None, 1.96],
    "directing_traffic": [0.25, 0.56, 0.89, 1.00, None, 2.04],
    "jumping": [0.39, 0.60, 1.36, 1.56, None, 2.01],
    "running": [0.28, 0.41, 0.52, 0.57, None, 0.67],
    "soccer": [0.26, 0.44, 0.75, 0.87, None, 1.56],
    "walking": [0.35, 0.44, 0.45, 0.50, None, 0.78],
    "washwindow": [0.30, 0.47, 0.80, 1.01, None, 1.39],
}
PAPER_AVERAGE_5 = [0.33, 0.50, 0.83, 0.94, None, 1.39]
# Human3.6M: Li et al. 2018, Tables 1 and 2, "Ours"
PAPER_H36M = {
    "walking": [0.33, 0.54, 0.68, 0.73, None, 0.92],
    "eating": [0.22, 0.36, 0.58, 0.71, None, 1.24],
    "smoking": [0.26, 0.49, 0.96, 0.92, None, 1.62],
    "discussion": [0.32, 0.67, 0.94, 1.01, None, 1.86],
    "directions": [0.39, 0.60, 0.80, 0.91, None, 1.45],
    "greeting": [0.51, 0.82, 1.21, 1.38, None, 1.72],
    "phoning": [0.59, 1.13, 1.51, 1.65, None, 1.81],
    "posing": [0.29, 0.60, 1.12, 1.37, None, 2.65],
    "purchases": [0.63, 0.91, 1.19, 1.29, None, 2.52],
    "sitting": [0.39, 0.61, 1.02, 1.18, None, 1.67],
    "sittingdown": [0.41, 0.78, 1.16, 1.31, None, 2.06],
    "takingphoto": [0.23, 0.49, 0.88, 1.06, None, 1.40],
    "waiting": [0.30, 0.62, 1.09, 1.30, None, 2.50],
    "walkingdog": [0.59, 1.00, 1.32, 1.44, None, 1.92],
    "walkingtogether": [0.27, 0.52, 0.71, 0.74, None, 1.28],
}


def paper_mean(actions, paper=PAPER_H36M):
    """The paper's own figures averaged over `actions` (None where it gives none)."""
    cols = list(zip(*[paper[a] for a in actions]))
    return [None if any(v is None for v in c) else sum(c) / len(c) for c in cols]


def cell(v, ci=None):
    if v is None:
        return "-"
    return f"{v:.3f}" if ci is None else f"{v:.3f} ± {ci:.3f}"


def row(name, values, horizons, cis=None):
    cells = [cell(values.get(str(h)), (cis or {}).get(str(h))) for h in horizons]
    return f"| {name} | " + " | ".join(cells) + " |"


def paper_row(values):
    return "| paper (ConvSeq2Seq) | " + " | ".join(cell(v) for v in values) + " |"


def table(report, title, with_paper, metric=""):
    """metric "" is the Euler error; "_mpjpe" the position error (keys model_mpjpe, ...)."""
    h36m = report.get("protocol") == "h36m"
    paper_of = PAPER_H36M if h36m else PAPER
    horizons = report[H.JSON_KEY]
    out = [f"### {title}", "", "| | " + " | ".join(f"{h} ms" for h in horizons) + " |",
           "|---|" + "---|" * len(horizons)]
    for action, entry in report["actions"].items():
        if entry == "absent" or isinstance(entry, str):
            what = (f"not evaluable: no `{os.path.basename(report['absent_files'][action])}` for subject 5"
                    if h36m else "absent: no test file in the data set")
            out.append(f"| **{action}** | {what} |" + " |" * (len(horizons) - 1))
            continue
        ci = entry.get(f"model{metric}_ci95")
        zci = entry.get(f"zero_velocity{metric}_ci95")
        out.append(row(f"**{action}** model", entry["model" + metric], horizons, ci))
        out.append(row("zero-velocity", entry["zero_velocity" + metric], horizons, zci))
        if with_paper and action in paper_of:
            out.append(paper_row(paper_of[action]))
    for key, label in (("average", f"average over the {len(report.get('average', {}).get('actions', []))} "
                                   f"{'evaluable ' if h36m else ''}actions" + ("" if h36m else " present")),
                       ("average_5", "average of basketball, jumping, running, soccer, walking")):
        avg = report.get(key)
        if not avg:
            continue
        out.append(row(f"**{label}** model", avg["model" + metric], horizons, avg.get(f"model{metric}_ci95")))
        out.append(row("zero-velocity", avg["zero_velocity" + metric], horizons,
                       avg.get(f"zero_velocity{metric}_ci95")))
        if with_paper and key == "average_5":
            out.append(paper_row(PAPER_AVERAGE_5))
        if with_paper and h36m and key == "average":
            out.append(paper_row(paper_mean(avg["actions"])))
    return "\n".join(out)


def verdict_h36m(report, report64=None):
    """Issue 23, item 5: the mean over the evaluable actions against the paper's mean of its
    own figures for them and against zero-velocity, with the 95 % half-width where known."""
    avg = report["average"]
    paper = paper_mean(avg["actions"])
    lines = []
    for h, p in zip(report[H.JSON_KEY], paper):
        ours, zero = avg["model"][str(h)], avg["zero_velocity"][str(h)]
        half = (report64 or {}).get("average", {}).get("model_ci95", {}).get(str(h))
        parts = [f"{h} ms: {ours:.3f}"]
        if p is not None:
            if ours <= p:
                parts.append(f"at or below the paper's {p:.3f}")
            else:
                gap = ours - p
                within = half is not None and gap < half
                parts.append(f"ABOVE the paper's {p:.3f} by {gap:.3f}" +
                             (f", inside the 95 % half-width {half:.3f} of the 64-window mean" if within else ""))
        parts.append(("below" if ours < zero else "NOT below") + f" zero-velocity {zero:.3f}")
        if report64:
            m64 = report64["average"]["model"][str(h)]
            parts.append(f"64 windows: {m64:.3f} ± {half:.3f}" if half is not None else f"64 windows: {m64:.3f}")
        lines.append("- " + ", ".join(parts))
    return "\n".join(lines)


def verdict(report):
    avg = report["average_5"]["model"]
    zero = report["average_5"]["zero_velocity"]
    lines = []
    for h, paper in zip(report[H.JSON_KEY], PAPER_AVERAGE_5):
        ours = avg[str(h)]
        parts = [f"{h} ms: {ours:.3f}"]
        if paper is not None:
            parts.append(("at or below" if ours <= paper else "ABOVE") + f" the paper's {paper:.2f}")
        parts.append(("below" if ours < zero[str(h)] else "NOT below") + f" zero-velocity {zero[str(h)]:.3f}")
        lines.append("- " + ", ".join(parts))
    return "\n".join(lines)


def machine():
    """This machine's CPU model name (lscpu), or "?"."""
    try:
        return [l.split(":", 1)[1].strip() for l in
                subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines()
                if l.startswith("Model name")][0]
    except (OSError, IndexError):
        return "?"


def stage_from_run(status_path, log_path, title, exported_step, init_sha=None, exported="best"):
    """One training stage of weights/provenance.json, from a train.py run's status.json and
    train.log: the arguments of the log's "start: {...}" line (a later --resume logs none, so
    flags changed at a resume must go into the stage's "note"), steps, wall time, validation
    history (with the EMA's figure beside each step's, from the log's "EMA(...)" lines, when
    the run kept one). exported: "best" (best.pt) or "ema" (best_ema.pt) passed the stage on."""
    status = json.load(open(status_path))
    log = open(log_path).read().splitlines()
    start = next(l for l in log if "start: {" in l)
    a = ast.literal_eval(start.split("start: ", 1)[1])
    flags = (["--dataset h36m"] if a.get("dataset") == "h36m" else []) + (
        [f"--representation {a['representation']}"] if a.get("representation", "angles") != "angles" else []) + [
        "--no-adversarial" if not a["adversarial"] else "--adversarial"]
    if a.get("init_from"):
        flags.append(f"--init-from {a['init_from']}")
    a.setdefault("l2_on", "all")  # runs from before the flag penalised the biases too (train.py's resume)
    for key, flag, default in (("data", "--data", None), ("iters", "--iters", 20000), ("batch", "--batch", 16),
                               ("lr", "--lr", 5e-5), ("decay", "--decay", 0.99),
                               ("decay_every", "--decay-every", 10000), ("eta", "--eta", 0.95), ("l2", "--l2", 0.001),
                               ("l2_on", "--l2-on", "weights"), ("init", "--init", "pytorch"),
                               ("ema", "--ema", 0.0), ("adv_weight", "--adv-weight", 0.01),
                               ("phases", "--phases", 1), ("raw_weight", "--raw-weight", 0.0),
                               ("cls_weight", "--cls-weight", None), ("seed", "--seed", None),
                               ("threads", "--threads", None), ("device", "--device", "auto"),
                               ("val_every", "--val-every", 1000),
                               ("val_windows", "--val-windows", 8), ("speeds", "--speeds", ""),
                               ("extra_walking", "--extra-walking", 0.0)):
        if key == "data" and os.path.normpath(a.get(key, "")).endswith(
                tuple(os.path.join("shared", "data", d) for d in ("cmu_mocap", "h36m"))):
            continue  # the default root, wherever the checkout is
        if key == "adv_weight" and not a.get("adversarial"):
            continue
        if key in a and a[key] != default:
            flags.append(f"{flag} {a[key]}")
    for key, flag in (("anneal", "--anneal"), ("mirror", "--mirror")):
        if a.get(key):
            flags.append(flag)
    flags.append(f"--out {a['out']}")
    stamps = [re.match(r"\[(.*?)\]", l).group(1) for l in (log[0], log[-1]) if l.startswith("[")]
    ema_at = {int(m.group(1)): float(m.group(2)) for m in
              (re.search(r"val step (\d+): EMA\([^)]*\).*? mean ([0-9.]+)", l) for l in log) if m}
    if exported not in ("best", "ema"):
        raise SystemExit(f"model_card.py stage: --exported {exported}: must be best or ema")
    if exported == "ema" and exported_step not in ema_at:
        raise SystemExit(f"model_card.py stage: {log_path}: no EMA validation at step {exported_step}")
    return {
        "title": title,
        "command": "tools/.venv/bin/python -m tools.train " + " ".join(flags),
        "init_from_sha256": init_sha,
        "iters": status.get("iters"), "steps": status.get("step"), "exported_step": exported_step,
        "elapsed_h": round(status.get("elapsed_s", 0) / 3600, 2),
        "log_first": stamps[0] if stamps else "?", "log_last": stamps[-1] if stamps else "?",
        "val_windows": a.get("val_windows", 8), "l2_on": a.get("l2_on"), "adversarial": a.get("adversarial"),
        "cls_weight": a.get("cls_weight"), "mirror": bool(a.get("mirror")), "speeds": a.get("speeds", ""),
        "extra_walking": a.get("extra_walking", 0.0), "machine": machine(),
        "exported": exported,
        "val_history": [dict({"step": v["step"], "val": round(v["val"], 4)},
                             **({"ema": round(ema_at[v["step"]], 4)} if v["step"] in ema_at else {}))
                        for v in status.get("val_history", [])],
    }


def training_section(prov, cpu):
    stages = prov["stages"]
    out = []
    for i, st in enumerate(stages):
        windows = st.get("val_windows", 8)
        has_ema = any("ema" in v for v in st["val_history"])
        head = "| step | validation |" + (" EMA of the weights |" if has_ema else "") + "\n|---|---|" + (
            "---|" if has_ema else "")
        # An angle run's validation is a loss near 1 (4 decimals); a positions run's is in mm (2).
        fmt = (lambda x: f"{x:.2f}") if any(v["val"] >= 10 for v in st["val_history"]) else (lambda x: f"{x:.4f}")
        lines = "\n".join(f"| {v['step']:,} | {fmt(v['val'])} |" + (f" {fmt(v['ema'])} |" if "ema" in v else
                                                                 (" - |" if has_ema else ""))
                          for v in st["val_history"])
        done = st["steps"] == st["iters"]
        reached = (f"completed all {st['iters']:,} steps" if done else
                   f"stopped at step {st['steps']:,} of {st['iters']:,}")
        init = (f" (`--init-from` was then the file of sha256 `{st['init_from_sha256'][:16]}…`: stage {i}'s "
                f"weights, shipped until this stage)" if st.get("init_from_sha256") else "")
        out.append(f"""### Stage {i + 1}: {st['title']}

- Command: `{st['command']}`{init}{(chr(10) + "  (" + st['note'] + ")") if st.get('note') else ""}{(chr(10) + "- Source of this stage's figures: " + st['source'] + ".") if st.get('source') else ""}
- Iterations: {reached}; the weights passed on are {"the exponential moving average of the weights at step" if st.get("exported") == "ema" else "those of step"} {st['exported_step']:,}
  ({"`best_ema.pt`: the EMA's best validation" if st.get("exported") == "ema" else "`best.pt`: best validation"}).
- Wall time: {st['elapsed_h']:.1f} h of training (the log runs from {st['log_first']} to {st['log_last']}, pauses between resumes included), on {st.get('machine', cpu)}
  (2 vCPUs, shared with builds).
- Validation ({windows} windows per file):

{head}
{lines}
""")
    return "\n".join(out)


POSITION_PROTOCOLS = {"srnn": "the 8 SRNN windows (LTD)", "256": "256 windows (HisRepItself, siMLPe)",
                      "all": "every window (PGBIG's function at a 50-frame seed)"}


def top1_line(report, report64=None):
    """The classifier's top-1 on the protocol's windows (motionpred eval's "top1"), per action
    and over all of them; empty when the report has none."""
    avg = report.get("average", {})
    if "top1" not in avg:
        return ""
    per = ", ".join(f"{a} {100 * v['top1']:.0f} %" for a, v in report["actions"].items()
                    if isinstance(v, dict) and "top1" in v)
    more = ""
    if report64 and "top1" in report64.get("average", {}):
        more = f"; with 64 windows, {100 * report64['average']['top1']:.1f} %"
    return (f"\nClassifier top-1 of the action logits on the {report['windows']} windows' seeds: "
            f"{100 * avg['top1']:.1f} % over the {len(avg['actions'])} actions ({per}){more}.\n")


def row_mm(name, values, horizons):
    """A table row of millimetres, one decimal as the field prints them ("-" where none)."""
    return f"| {name} | " + " | ".join("-" if values.get(h) is None else f"{values[h]:.1f}" for h in horizons) + " |"


def positions_section(reports):
    """The Human3.6M position protocols (docs/EVALUATION.md): per protocol the mean over the
    evaluable actions of the model and zero-velocity, the published rows beside them, and
    where the model is above zero-velocity. reports: `motionpred eval --metric mpjpe --windows
    P --json` outputs."""
    if not reports:
        return ""
    out = ["## Position protocols (MPJPE, mm)", "",
           "The field's protocols since 2019 (docs/EVALUATION.md names each reference): 3-D joint",
           "error in millimetres, 32 joints of which 22 are predicted, root position and rotation",
           "removed, at the horizon frame. Measured with",
           "`build/motionpred eval -m weights/h36m.safetensors -d ../shared/data/h36m --metric mpjpe "
           "--windows P --json` for P = " + ", ".join(r["window_protocol"] for r in reports) + ".", ""]
    for r in reports:
        avg = r["average"]
        n = len(avg["actions"])
        hs = [str(h) for h in r[H.JSON_KEY]]
        out += [f"### {POSITION_PROTOCOLS.get(r['window_protocol'], r['window_protocol'])}", "",
                "| | " + " | ".join(f"{h} ms" for h in hs) + " |", "|---" * (len(hs) + 1) + "|"]
        out.append(row_mm(f"**mean over the {n} evaluable actions** model", avg["model_mpjpe"], hs))
        out.append(row_mm("zero-velocity", avg["zero_velocity_mpjpe"], hs))
        for p in r.get("published", []):
            if p.get("mean_same_actions"):
                out.append(row_mm(f"{p['system']} (published, same {n} actions)", p["mean_same_actions"], hs))
            out.append(row_mm(f"{p['system']} (published, its {p['actions_in_mean']} actions: not comparable "
                              f"with a mean over {n})", p["mean_all_actions"], hs))
        out.append("")
        acts = [a for a in avg["actions"]]
        above_1000 = [a for a in acts if r["actions"][a]["model_mpjpe"]["1000"] > r["actions"][a]["zero_velocity_mpjpe"]["1000"]]
        above_all = [a for a in acts if all(r["actions"][a]["model_mpjpe"][h] > r["actions"][a]["zero_velocity_mpjpe"][h]
                                            for h in hs)]
        worse = avg["model_mpjpe"]["1000"] > avg["zero_velocity_mpjpe"]["1000"]
        out.append(f"- At 1000 ms the model is {'ABOVE' if worse else 'below'} zero-velocity on the mean "
                   f"({avg['model_mpjpe']['1000']:.1f} against {avg['zero_velocity_mpjpe']['1000']:.1f} mm) and above it in "
                   f"{len(above_1000)} of the {n} actions ({', '.join(above_1000) or 'none'}); above it at every "
                   f"horizon in {len(above_all)} ({', '.join(above_all) or 'none'}).")
        if "top1" in avg:
            out.append(f"- Classifier top-1 of the action logits on these windows' seeds: {100 * avg['top1']:.1f} %.")
        for p in r.get("published", []):
            if p.get("note"):
                out.append(f"- {p['system']}: {p['note']}; source: {p['source']}.")
            else:
                out.append(f"- {p['system']}: source: {p['source']}.")
        out.append("")
    return "\n".join(out) + "\n"


def h36m_card(args, sha, size, report8, report64, prov, cpu, total_h):
    last = prov["stages"][-1]
    name = os.path.basename(args.weights)
    absent = report8.get("absent_files", {})
    card = f"""# weights/h36m.safetensors: ConvSeq2Seq for Human3.6M

A format-v1 model (docs/FORMAT.md) of the convolutional sequence-to-sequence network
(Li et al., CVPR 2018) for Human3.6M, the dataset of the paper's Tables 1 and 2, trained
with the reference PyTorch module (`tools/reference.py`) by `python -m tools.train --dataset h36m`
and exported by `tools/export.py`. This card is written by `tools/model_card.py`: every
evaluation figure is what `motionpred eval` printed, and the validation table is the run's
own record, kept in `weights/h36m.provenance.json`.

**Licence.** Trained on Human3.6M (vision.imar.ro/human3.6m), whose licence allows academic
research only: this model is for research use. No Human3.6M data is in this repository;
the weights hold the training set's per-dimension mean and standard deviation (the
normalization every format-v1 model carries).

| | |
|---|---|
| file | `weights/{name}`, {size:,} bytes |
| sha256 | `{sha}` |
| network | SAME padding, D = 54 of 99 raw dims, seed 50 frames (long-term encoder: first 49), window 20, channels 64/128/128, hidden 512, decoder 512, 5,925,061 parameters |
| classes | walking, eating, smoking, discussion, directions, greeting, phoning, posing, purchases, sitting, sittingdown, takingphoto, waiting, walkingdog, walkingtogether (the original's order; long-term encoder logits, trained with cross-entropy weight {last.get("cls_weight")}) |
| frames | 40 ms apart (the 50 Hz files' every second row) |

## Training

- Data: `../shared/data/h36m`, subjects 1, 6, 7, 8, 9 and 11 (166 files, 360,168 raw frames;
  subjects 7 and 9 lack some files, see that folder's README). Normalization statistics
  from all raw frames of those files; dims with std < 1e-4 unused (D = 54).
- Validation (never subject 5): subject 11, sub-action 2 of each action (15 files), held out
  of training; 8 windows a file drawn as the test protocol draws them within a sub-action;
  the mean Euler error over 80..1000 ms. Training windows come from the other 151 files.
- Recipe: Adam, batch 16, 75-frame windows from a random training file, eta = 0.95 window
  mixing, dropout, L2 0.001 * sum(w^2) / 2 on the weights, MSE over the 25 predicted frames,
  plus the class cross-entropy (weight {last.get("cls_weight")}); adversarial regularizer
  {"on" if last.get("adversarial") else "off"}; the learning rate and step count of the
  stage below (docs/TRAINING.md says why they differ from the original's 5e-5 x 20,000).
- {len(prov["stages"])} stage(s), {total_h:.1f} h of training in all:

{training_section(prov, cpu)}
## Evaluation (docs/EVALUATION.md, `motionpred eval`)

`build/motionpred eval -m weights/h36m.safetensors -d ../shared/data/h36m` (subject 5, the
SRNN seeds: 8 windows per action alternating between its two sub-actions; Euler-angle error
in radians). {len(absent)} of the 15 actions are not evaluable here because one of their
subject-5 files is missing ({", ".join(f"{a}: `{os.path.basename(p)}`" for a, p in absent.items())}); they are
never estimated from the other file.

{table(report8, "8 windows (the paper's protocol)", True)}

Against the targets (the mean over the {len(report8["average"]["actions"])} evaluable actions, against the
paper's mean of its own figures for the same actions and against zero-velocity):

{verdict_h36m(report8, report64)}
"""
    if report64:
        card += f"""
With 64 windows per action (`--windows 64`), mean ± 95% interval:

{table(report64, "64 windows", False)}
"""
    card += f"""
The mean per-joint position error (Human3.6M skeleton, millimetres; root position and
rotation removed; the paper reports no such figure):

{table(report8, "Position error, 8 windows", False, "_mpjpe")}

`weights/h36m.eval.json` holds the same protocol computed by the Python reference
(`python -m tools.eval_fixture eval --model weights/h36m.safetensors --out weights/h36m.eval.json`);
`tests/test_eval.cpp` checks that the C++ evaluation equals it within 1e-4.

"""
    card += top1_line(report8, report64)
    card += positions_section([json.load(open(p)) for p in (args.positions or [])])
    return card


# The target for the positions model: the published ConvSeq2Seq row retrained on 3-D
# positions (HisRepItself's 256-window table, 15 actions), mm at 80 .. 1000 ms.
POSITIONS_TARGET_256 = [16.6, 33.3, 61.4, 72.7, 90.7, 124.2]


def read_config(path):
    """The format-v1 config and the tensors' shapes of a safetensors file (standard library)."""
    with open(path, "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        header = json.loads(f.read(n))
    meta = header.pop("__metadata__", {})
    return json.loads(meta.get("config", "{}")), {k: v["shape"] for k, v in header.items()}


def parameter_count(shapes):
    count = 0
    for name, shape in shapes.items():
        if not name.startswith(("norm.", "prior.")):
            size = 1
            for d in shape:
                size *= d
            count += size
    return count


def row_mm_ci(name, values, horizons, cis=None):
    """row_mm with the 95 % half-width beside each cell where the report has one."""
    cis = cis or {}
    return f"| {name} | " + " | ".join(
        "-" if values.get(h) is None else f"{values[h]:.1f}" + (f" ± {cis[h]:.1f}" if cis.get(h) is not None else "")
        for h in horizons) + " |"


def positions_protocol_table(r):
    """One protocol's per-action table of a positions model (model, zero-velocity, mm), then
    the mean over the evaluable actions and the published rows of that protocol."""
    hs = [str(h) for h in r[H.JSON_KEY]]
    avg = r["average"]
    n = len(avg["actions"])
    out = [f"### {POSITION_PROTOCOLS.get(r['window_protocol'], r['window_protocol'])}, {r['windows']} windows per "
           f"action{' (the most any action has)' if r['window_protocol'] == 'all' else ''}", "",
           "| | " + " | ".join(f"{h} ms" for h in hs) + " |", "|---" * (len(hs) + 1) + "|"]
    for action, entry in r["actions"].items():
        if not isinstance(entry, dict):
            what = f"not evaluable: no `{os.path.basename(r['absent_files'][action])}` for subject 5"
            out.append(f"| **{action}** | {what} |" + " |" * (len(hs) - 1))
            continue
        out.append(row_mm_ci(f"**{action}** model", entry["model_mpjpe"], hs, entry.get("model_mpjpe_ci95")))
        out.append(row_mm_ci("zero-velocity", entry["zero_velocity_mpjpe"], hs, entry.get("zero_velocity_mpjpe_ci95")))
    out.append(row_mm_ci(f"**mean over the {n} evaluable actions** model", avg["model_mpjpe"], hs,
                         avg.get("model_mpjpe_ci95")))
    out.append(row_mm_ci("zero-velocity", avg["zero_velocity_mpjpe"], hs, avg.get("zero_velocity_mpjpe_ci95")))
    for p in r.get("published", []):
        if p.get("mean_same_actions"):
            out.append(row_mm(f"{p['system']} (published, same {n} actions)", p["mean_same_actions"], hs))
        out.append(row_mm(f"{p['system']} (published, its {p['actions_in_mean']} actions: not comparable "
                          f"with a mean over {n})", p["mean_all_actions"], hs))
    return "\n".join(out)


def positions_verdict(r):
    """Against zero-velocity on the mean and per action at 80-400 ms; for the 256 protocol,
    against the issue's target too (a 15-action mean: said, not hidden)."""
    hs = [str(h) for h in r[H.JSON_KEY]]
    avg = r["average"]
    model, zero, ci = avg["model_mpjpe"], avg["zero_velocity_mpjpe"], avg.get("model_mpjpe_ci95", {})
    lines = []
    not_below = [h for h in hs if not model[h] < zero[h]]
    lines.append(f"- Mean over the {len(avg['actions'])} evaluable actions: "
                 + ("below zero-velocity at every horizon" if not not_below else
                    "NOT below zero-velocity at " + ", ".join(f"{h} ms" for h in not_below)) + ".")
    short = [h for h in hs if int(h) <= 400]
    above = []
    for a in avg["actions"]:
        m, z = r["actions"][a]["model_mpjpe"], r["actions"][a]["zero_velocity_mpjpe"]
        at = [f"{h} ms: {m[h]:.2f} against {z[h]:.2f}" for h in short if not m[h] < z[h]]
        if at:
            above.append(f"{a} ({'; '.join(at)})")
    lines.append("- Per action at 80-400 ms: " + ("below zero-velocity in every action" if not above else
                                                 "NOT below zero-velocity in " + ", ".join(above)) + ".")
    if r["window_protocol"] == "256":
        parts = []
        for h, t in zip(hs, POSITIONS_TARGET_256):
            half = ci.get(h)
            gap = model[h] - t
            verdict = f"at or below {t}" if gap <= 0 else f"ABOVE {t} by {gap:.1f}, " + (
                ("inside" if gap < half else "OUTSIDE") + f" the 95 % half-width {half:.1f}" if half is not None
                else "with no interval")
            parts.append(f"{h} ms {model[h]:.1f} ({verdict})")
        lines.append("- Against the target (the 3-D-retrained ConvSeq2Seq row of HisRepItself's table, a mean "
                     "over 15 actions; ours is over the evaluable ones): " + "; ".join(parts) + ".")
    if "top1" in avg:
        lines.append(f"- Classifier top-1 of the action logits on these windows' seeds: {100 * avg['top1']:.1f} %.")
    return "\n".join(lines)


def positions_card(args, sha, size, config, shapes, reports, prov, cpu, total_h):
    """The card of a Human3.6M positions model (docs/EVALUATION.md, "Positions models"):
    reports are `motionpred eval --windows P --json` of it, 256 first when given."""
    last = prov["stages"][-1]
    name = os.path.basename(args.weights)
    protocols = [r["window_protocol"] for r in reports]
    reports = sorted(reports, key=lambda r: {"256": 0, "all": 1, "srnn": 2}.get(r["window_protocol"], 3))
    first = reports[0]
    evaluations = "\n\n".join(positions_protocol_table(r) + "\n\n" + positions_verdict(r) for r in reports)
    joints = ", ".join(config.get("joints", []))
    return f"""# weights/{name}: ConvSeq2Seq on 3-D joint positions for Human3.6M

A format-v1 model (docs/FORMAT.md) of the convolutional sequence-to-sequence network
(Li et al., CVPR 2018) trained on Human3.6M joint positions instead of exp-maps: frames in
and out are the positions of the 22 joints the field's position protocols predict, in mm,
relative to the root with the global translation and rotation removed (docs/FORMAT.md, "What
a frame holds"). Trained with the reference PyTorch module by `python -m tools.train --dataset
h36m --representation xyz` and exported by `tools/export.py`. This card is written by
`tools/model_card.py`: every evaluation figure is what `motionpred eval` printed, and the
validation table is the run's own record, kept in `weights/{name.removesuffix('.safetensors')}.provenance.json`.

**Licence.** Trained on Human3.6M (vision.imar.ro/human3.6m), whose licence allows academic
research only: this model is for research use. No Human3.6M data is in this repository;
the weights hold the training set's per-dimension mean and standard deviation (the
normalization every format-v1 model carries).

| | |
|---|---|
| file | `weights/{name}`, {size:,} bytes |
| sha256 | `{sha}` |
| network | {config.get("padding", "?").upper()} padding, D = {config.get("input_dim")} of {config.get("raw_dim")} values, seed {config.get("seed_length")} frames (long-term encoder: first {config.get("long_frames")}), window {config.get("window")}, channels {"/".join(str(c) for c in config.get("channels", []))}, hidden {config.get("hidden")}, decoder {config.get("decoder_hidden")}, {parameter_count(shapes):,} parameters |
| frames | `representation` {config.get("representation")}: x, y, z of {len(config.get("joints", []))} joints ({joints}), `units` {config.get("units")}, `coordinates` {config.get("coordinates")}; {config.get("frame_ms")} ms apart (the 50 Hz files' every second row) |
| classes | {", ".join(config.get("classes", [])) or "none"} (long-term encoder logits, cross-entropy weight {last.get("cls_weight")}) |

## Training

- Data: `../shared/data/h36m`, subjects 1, 6, 7, 8, 9 and 11, each frame turned into the 22
  joints' positions (docs/TRAINING.md, "Training the Human3.6M positions model").
- Validation (never subject 5): subject 11, sub-action 2 of each action, held out of training;
  MPJPE in mm over the protocol's 32 joints, the mean over 80..1000 ms.
- {len(prov["stages"])} stage(s), {total_h:.1f} h of training in all:

{training_section(prov, cpu)}
## Evaluation (docs/EVALUATION.md, "Positions models")

Subject 5, MPJPE in mm over the protocol's 32 joints (the model's 22, the 4 fixed ones and
the 6 copies), root position and rotation removed, at the horizon frame; zero-velocity (the
last seed frame held) beside it; mean ± 95 % half-width where a protocol has more than 8
windows. Measured with `build/motionpred eval -m weights/{name} -d ../shared/data/h36m
--windows P --json` for P = {", ".join(protocols)}.

{evaluations}

`weights/{os.path.splitext(name)[0]}.eval.json` holds the {first["window_protocol"]}-window protocol computed by the
Python reference (`python -m tools.eval_fixture positions --model weights/{name} --windows
{first["window_protocol"]} --out weights/{os.path.splitext(name)[0]}.eval.json`); `tests/test_protocols.cpp` checks that
the C++ evaluation equals it within 1e-6 of each value.
"""


def parse_args(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", default="weights/cmu.safetensors")
    ap.add_argument("--eval", help="motionpred eval --json output, 8 windows (an angles model)")
    ap.add_argument("--eval64", help="motionpred eval --windows 64 --json output")
    ap.add_argument("--provenance", default="weights/provenance.json", help="the training stages")
    ap.add_argument("--positions", action="append",
                    help="Human3.6M: motionpred eval --metric mpjpe --windows P --json output (repeat per P); "
                         "for a positions model, its evaluations")
    ap.add_argument("--out", default="weights/README.md")
    args = ap.parse_args(argv)
    config, _ = read_config(args.weights)
    if config.get("representation") == "positions":
        if not args.positions:
            ap.error(f"{args.weights} is a positions model: give its evaluations with --positions (one per protocol)")
    elif not args.eval:
        ap.error("--eval is required for an angles model")
    return args


def stage_main(argv):
    ap = argparse.ArgumentParser(prog="model_card.py stage")
    ap.add_argument("--status", required=True, help="the run's status.json")
    ap.add_argument("--log", required=True, help="the run's train.log")
    ap.add_argument("--title", required=True)
    ap.add_argument("--exported-step", type=int, required=True)
    ap.add_argument("--init-sha256", help="sha256 of the format-v1 file the run started from")
    ap.add_argument("--exported", default="best", choices=("best", "ema"),
                    help="which checkpoint was exported: best.pt or best_ema.pt")
    a = ap.parse_args(argv)
    print(json.dumps(stage_from_run(a.status, a.log, a.title, a.exported_step, a.init_sha256, a.exported), indent=1))


def write_card(path, card):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(card)
    os.replace(tmp, path)
    print(f"wrote {path}")


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "stage":
        stage_main(argv[1:])
        return
    args = parse_args(argv)
    with open(args.weights, "rb") as f:
        sha = hashlib.sha256(f.read()).hexdigest()
    size = os.path.getsize(args.weights)
    prov = json.load(open(args.provenance))
    cpu = machine()  # for stages recorded before they named their machine
    total_h = sum(st["elapsed_h"] for st in prov["stages"])
    config, shapes = read_config(args.weights)
    if config.get("representation") == "positions":
        reports = [json.load(open(p)) for p in args.positions]
        write_card(args.out, positions_card(args, sha, size, config, shapes, reports, prov, cpu, total_h))
        return
    report8 = json.load(open(args.eval))
    report64 = json.load(open(args.eval64)) if args.eval64 else None
    if report8.get("protocol") == "h36m":
        write_card(args.out, h36m_card(args, sha, size, report8, report64, prov, cpu, total_h))
        return
    write_card(args.out, cmu_card(sha, size, report8, report64, prov, cpu, total_h, shapes))


def prior_row(shapes, extra_walking=False):
    """The card's table row for the optional pose prior (tools/pose_prior.py), or nothing."""
    shape = shapes.get("prior.pose_covariance")
    if not shape:
        return ""
    frames = ("the raw training frames the normalization came from and train/walking_extra's (which a stage "
              "trained on; `--extra-walking`), about `norm.mean`" if extra_walking
              else "the raw training frames the normalization came from")
    return (f"| pose prior | `prior.pose_covariance`, {shape[0]} x {shape[1]}: the covariance of {frames} "
            "(`tools/pose_prior.py`), read by TrackerForecaster's fit, not by the network |\n")


def cmu_card(sha, size, report8, report64, prov, cpu, total_h, shapes=None):
    """The CMU model's card."""
    last = prov["stages"][-1]
    mirrored = [i + 1 for i, st in enumerate(prov["stages"]) if st.get("mirror")]
    mirror_text = ("" if not mirrored else f"""
  Stage {", ".join(map(str, mirrored))} also trains on every file's left-right reflection
  (`--mirror`, `data.mirror_raw`: the motion reflected through the vertical x = 0 plane, left
  and right joints swapped); the statistics stay those of the original frames.""")
    extra = [(i + 1, st["extra_walking"]) for i, st in enumerate(prov["stages"]) if st.get("extra_walking")]
    if extra:
        mirror_text += "".join(f"""
  Stage {i} also draws {100 * p:.0f} % of its windows from the 40 `train/walking_extra` files
  (19,981 raw frames, labelled walking; `--extra-walking {p}`), not in the statistics. Its
  validation is then no longer independent of the training data (`test/walking_extra` takes
  are walks like those), so it overstates the gain for the other actions; the test figures
  below are the measure.""" for i, p in extra)

    card = f"""# weights/cmu.safetensors: ConvSeq2Seq for CMU motion capture

A format-v1 model (docs/FORMAT.md) of the convolutional sequence-to-sequence network
(Li et al., CVPR 2018) for the CMU motion-capture subset, trained with the reference
PyTorch module (`tools/reference.py`) by `tools/train.py` and exported by `tools/export.py`.
This card is written by `tools/model_card.py` from the files named in its docstring:
every evaluation figure below is what `motionpred eval` printed, and each stage's
validation table is that run's own record, kept in `weights/provenance.json`.

| | |
|---|---|
| file | `weights/cmu.safetensors`, {size:,} bytes |
| sha256 | `{sha}` |
| network | valid padding, D = 70 of 117 raw dims, seed 50 frames (long-term encoder: first 49), window 20, channels 64/128/128, hidden 512, decoder 512, 3,373,390 parameters |
| classes | {", ".join(report8.get("classes", [])) or "basketball, basketball_signal, directing_traffic, jumping, running, soccer, walking, washwindow"} (long-term encoder logits, trained with cross-entropy weight {last.get("cls_weight")}) |
| frames | 40 ms apart (the data files' every second row) |
{prior_row(shapes or {}, bool(extra))}
## Training

- Data: `../shared/data/cmu_mocap/train/`, the 7 actions with training files (33,794 raw
  frames; `directing_traffic` has only files 1 and 4; `washwindow` has no training data at
  all). Normalization statistics from all raw training frames; dims with std < 1e-4 unused.{mirror_text}
- Recipe (docs/TRAINING.md, the original recipe): Adam 5e-5 (x0.99 every 10,000 steps), batch 16, 75-frame
  windows from a random training file, eta = 0.95 window mixing, dropout, L2
  0.001 * sum(w^2) / 2 on every weight and on the FC biases (`--l2-on all`: the first run
  predates the flag; the original penalises weights only, which is now the default), MSE
  over the 25 predicted frames, plus the class cross-entropy (weight {last.get("cls_weight")}).
  Adversarial regularizer: {"on" if last.get("adversarial") else "off (`--no-adversarial`): with the discriminator a step costs 2.5x on these 2 cores"}.
- {len(prov["stages"])} stage(s), {total_h:.1f} h of training in all; each stage below, from
  `weights/provenance.json` (`python -m tools.model_card stage` writes a stage from a run's
  `status.json` and `train.log`).
- Validation (never the test files): the paper's protocol (docs/EVALUATION.md) on the 18 `test/walking_extra`
  files, mean Euler error over 80..1000 ms.
- Where this differs from the original code, the runs that were tried, and the class
  weight's effect on the forecast error (none measurable): [docs/TRAINING.md](../docs/TRAINING.md).

{training_section(prov, cpu)}
## Evaluation (docs/EVALUATION.md, `motionpred eval`)

`build/motionpred eval -m weights/cmu.safetensors -d ../shared/data/cmu_mocap` (Euler-angle
error in radians; 8 windows per action as in the paper, so single cells are noisy):

{table(report8, "8 windows (the paper's protocol)", True)}

Against the targets (average of the five actions with both training and test data here):

{verdict(report8)}
"""
    if report64:
        card += f"""
With 64 windows per action (`--windows 64`), mean ± 95% interval; less noisy than the
8-window protocol:

{table(report64, "64 windows", False)}
"""
    card += f"""
`motionpred eval` also prints the mean per-joint position error as LTD's CMU 3-D protocol
counts it (the paper's 8 windows; 38 joints of which 25 are predicted, root position and
rotation removed; in the CMU skeleton's units, LTD's, 0.88 mm each; docs/EVALUATION.md). LTD
publishes only its mean over all 8 actions (11.5 / 20.4 / 37.8 / 46.8 / - / 96.5, README of
github.com/wei-mao-2019/LearnTrajDep), not comparable with a mean over the 6 actions present:

{table(report8, "Position error, 8 windows", False, "_mpjpe")}
"""
    if report64:
        card += f"""
{table(report64, "Position error, 64 windows", False, "_mpjpe")}
"""
    running = report8["actions"].get("running", {})
    running_possible = running.get("possible_starts", "?") if isinstance(running, dict) else "?"
    running_distinct = running.get("distinct_windows", "?") if isinstance(running, dict) else "?"
    card += f"""
`weights/cmu.eval.json` holds the same protocol computed by the Python reference
(`python -m tools.eval_fixture eval --model weights/cmu.safetensors --out weights/cmu.eval.json`);
`tests/test_eval.cpp` checks that the C++ evaluation equals it within 1e-4.
{top1_line(report8, report64)}
## Limits

- `washwindow` had no training data: its row measures generalization from other actions
  (and the classifier never names it).
- `basketball_signal` and `directing_traffic` have no test files here, so they are absent.
- The `running` test file is short (82 frames after taking every second row): its 8
  windows are drawn from only {running_possible} possible starts, {running_distinct} of them distinct (a repeated
  window counts each time it is drawn, as in the protocol).
- 8 windows per action make single cells noisy (see the 64-window table).
- What the network reads of a seed (the specification's valid-padding geometry at D = 70, pinned by
  `WhatTheNetworkSees.CmuGeometryNeverReadsTheLastThreeDimsAndReadsFrame48FromStep3On`):
  neither encoder reads the last three normalized dims (raw columns 111-113, joint 36's
  exp-map; joint 37's columns 114-116 are not among the used dims at all), which follow the
  last seed frame plus what the decoder infers from the other joints; and the first three predicted frames do not depend on seed frame 48 (the long-term
  encoder reads frames 0-47, the first short-term window frames 30-45; frame 49 enters
  through the residual).
"""
    return card


if __name__ == "__main__":
    main()
