#!/usr/bin/env bash
# Ships a new weights/cmu.safetensors from a train.py checkpoint, with everything that is
# generated from the shipped file: the training stages (weights/provenance.json), the model
# card (weights/README.md), the Python reference's evaluation (weights/cmu.eval.json, which
# tests/test_eval.cpp compares with the C++ one) and the quick-start picture.
#
#   scripts/reship.sh [--new-lineage] CHECKPOINT STAGE.json [STAGE.json ...]
#
# CHECKPOINT: the run's best.pt or best_ema.pt. Each STAGE.json comes from
#   tools/.venv/bin/python tools/model_card.py stage --status RUN/status.json --log RUN/train.log \
#       --title "..." --exported-step N [--exported best|ema] [--init-sha256 SHA] > STAGE.json
# The stages are appended to weights/provenance.json (a fine-tune of the shipped model), or,
# with --new-lineage, replace its stages (a model that does not descend from the shipped
# one, e.g. a run from scratch and its annealed continuation).
# Needs tools/.venv (PyTorch), a built build/motionpred and the data ($CONVMOTION_DATA, default
# ../shared/data/cmu_mocap). Nothing is committed; the script ends by listing the
# hand-written docs that still quote the previous model.
set -euo pipefail
cd "$(dirname "$0")/.."
py=tools/.venv/bin/python
mp=build/motionpred
data=${CONVMOTION_DATA:-../shared/data/cmu_mocap}

replace=0
if [ "${1:-}" = --new-lineage ]; then replace=1; shift; fi
if [ $# -lt 2 ]; then
  sed -n '2,17p' "$0" >&2
  exit 2
fi
ckpt=$1; shift
for f in "$ckpt" "$@" "$py" "$mp"; do
  [ -e "$f" ] || { echo "reship.sh: $f: not found" >&2; exit 1; }
done

old_sha=$(sha256sum weights/cmu.safetensors | cut -c1-16)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Everything is written beside the repo first, so a failure leaves the shipped files as they were.
$py tools/export.py --checkpoint "$ckpt" --output "$tmp/cmu.safetensors"
$py - "$replace" "$tmp/provenance.json" "$@" <<'PY'
import json, sys
replace, out, stages = sys.argv[1] == "1", sys.argv[2], [json.load(open(p)) for p in sys.argv[3:]]
d = json.load(open("weights/provenance.json"))
d["stages"] = stages if replace else d["stages"] + stages
with open(out, "w") as f:
    json.dump(d, f, indent=1)
    f.write("\n")
PY
$mp eval -m "$tmp/cmu.safetensors" -d "$data" --json > "$tmp/eval8.json"
$mp eval -m "$tmp/cmu.safetensors" -d "$data" --windows 64 --json > "$tmp/eval64.json"
$py tools/eval_fixture.py eval --model "$tmp/cmu.safetensors" --data "$data" --out "$tmp/cmu.eval.json"
$py tools/cleanroom_eval.py --model "$tmp/cmu.safetensors" --data "$data" --motionpred "$mp"

# The evaluations name the file they read: the shipped path, not the temporary one.
for f in eval8 eval64 cmu.eval; do sed -i "s#$tmp/cmu.safetensors#weights/cmu.safetensors#g" "$tmp/$f.json"; done
cp "$tmp/cmu.safetensors" weights/cmu.safetensors
cp "$tmp/provenance.json" weights/provenance.json
cp "$tmp/cmu.eval.json" weights/cmu.eval.json
$py tools/model_card.py --weights weights/cmu.safetensors --eval "$tmp/eval8.json" --eval64 "$tmp/eval64.json" \
  --provenance weights/provenance.json
$mp render -m weights/cmu.safetensors -i data/samples/walking_1.txt --every 2 --start 100 --continuation \
  -o docs/images/quickstart-walking.png

echo "reship.sh: shipped $(sha256sum weights/cmu.safetensors | cut -c1-16)… (was $old_sha…)"
echo "reship.sh: hand-written files that quote the previous model (its sha256 or figures) need a look:"
grep -rl -e "$old_sha" README.md docs/ weights/ tools/*.py tests/*.cpp 2>/dev/null | grep -v '^weights/README.md$' || true
echo "  and every figure of the shipped model in README.md, docs/TRAINING.md and docs/EVALUATION.md"
