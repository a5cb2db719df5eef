"""train.py's recipe pieces: what the L2 penalty covers, the learning-rate schedules, EMA."""
import math
import os
import sys
from types import SimpleNamespace

import torch
import torch.nn as nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import train  # noqa: E402


def test_l2_penalty_covers_weights_only_by_default_and_biases_with_all():
    layer = nn.Linear(3, 2)
    with torch.no_grad():
        layer.weight.fill_(2.0)  # 6 weights: sum w^2 = 24
        layer.bias.fill_(1.0)    # 2 biases: sum b^2 = 2
    assert math.isclose(train.l2_penalty(layer, 0.001).item(), 0.001 * 24 / 2, rel_tol=1e-6)
    assert math.isclose(train.l2_penalty(layer, 0.001, "weights").item(), 0.001 * 24 / 2, rel_tol=1e-6)
    assert math.isclose(train.l2_penalty(layer, 0.001, "all").item(), 0.001 * 26 / 2, rel_tol=1e-6)


def test_learning_rate_staircase_and_linear_anneal():
    stair = SimpleNamespace(lr=5e-5, decay=0.99, decay_every=10000, anneal=False, iters=20000)
    assert train.lr_at(9999, stair) == 5e-5
    assert math.isclose(train.lr_at(10000, stair), 5e-5 * 0.99)
    lin = SimpleNamespace(lr=4e-5, decay=0.99, decay_every=10000, anneal=True, iters=4000)
    assert train.lr_at(0, lin) == 4e-5
    assert math.isclose(train.lr_at(1000, lin), 3e-5)
    assert train.lr_at(4000, lin) == 0.0


def test_parse_accepts_the_fine_tune_and_ema_flags():
    a = train.parse(["--init-from", "x.pt", "--anneal", "--l2-on", "all", "--ema", "0.999"])
    assert (a.init_from, a.anneal, a.l2_on, a.ema) == ("x.pt", True, "all", 0.999)
    d = train.parse([])
    assert (d.init_from, d.anneal, d.l2_on, d.ema) == (None, False, "weights", 0.0)
