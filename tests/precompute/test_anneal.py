"""The shared annealing loop: schedule, acceptance rule, budget, synchronisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfdiff.infra.executors import SerialExecutor
from brdfdiff.precompute.anneal import AnnealConfig, Annealer


def test_schedule_endpoints_and_step_floor():
    cfg = AnnealConfig(evaluations=10, t0=0.1, t_end=0.001, sigma0=0.2, sigma_min=0.05)
    assert cfg.temperature(0, 5) == pytest.approx(0.1)
    assert cfg.temperature(4, 5) == pytest.approx(0.001)
    assert cfg.temperature(2, 5) == pytest.approx(0.01)  # geometric: the middle is the mean
    assert cfg.temperature(0, 1) == cfg.t_end
    assert cfg.sigma(0.1) == pytest.approx(0.2)
    assert cfg.sigma(1e-9) == 0.05


def _s(score, feasible=True, violation=0.0):
    return {"score": score, "feasible": feasible, "violation": violation}


def test_acceptance_rule():
    acc = Annealer.accepts
    assert acc(_s(0.1), None, 0.01, 0.99)
    assert acc(_s(0.1), _s(0.5, False, 0.2), 0.01, 0.99)   # feasible beats infeasible
    assert not acc(_s(0.9, False, 0.1), _s(0.1), 0.01, 0.0)  # never the other way
    assert acc(_s(0, False, 0.1), _s(0, False, 0.2), 0.01, 0.99)
    assert not acc(_s(0, False, 0.3), _s(0, False, 0.2), 0.01, 0.0)
    assert acc(_s(0.21), _s(0.2), 1e-9, 0.999)            # improvement: always
    # worse by a relative 10 % at T = 0.1: accepted iff u < exp(-1)
    p = math.exp(-0.1 / (0.1 * 0.2) * 0.2)
    assert acc(_s(0.18), _s(0.2), 0.1, p - 1e-9)
    assert not acc(_s(0.18), _s(0.2), 0.1, p + 1e-9)


class _Toy:
    """Maximise -(x - 0.7)^2 with one 'render' per move; feasible when x < 0.9."""

    def __init__(self, cfg):
        self.cfg = cfg

    def rounds(self):
        return math.ceil(self.cfg.evaluations / self.cfg.chains)

    def propose(self, c, rng, cur, sigma):
        x = rng.random() if cur is None else cur["x"] + rng.normal(0, sigma)
        return float(min(max(x, 0.0), 1.0))

    def tasks(self, x):
        return [x]

    def candidate(self, cur, x, results):
        return {"x": x, "score": results[0], "feasible": x < 0.9,
                "violation": max(0.0, x - 0.9)}

    def on_evaluated(self, an, c, k, cand, accepted):
        if cand["feasible"] and (an.best is None or cand["score"] > an.best["score"]):
            an.best = dict(cand)
        an.log.append((an.evaluations, c, k, accepted))


def _score(x):
    return -(x - 0.7) ** 2


def test_budget_determinism_and_progress():
    cfg = AnnealConfig(evaluations=203, chains=4, seed=9, sync_every=5)
    runs = []
    for _ in range(2):
        an = Annealer(cfg, _Toy(cfg), _score)
        while not an.done:
            an.step(SerialExecutor())
        runs.append(an)
    a, b = runs
    assert a.evaluations == 203 and len(a.log) == 203  # the last round runs 3 chains
    assert a.log == b.log and a.best == b.best
    assert abs(a.best["x"] - 0.7) < 0.02
    assert np.all(np.diff([row[0] for row in a.log]) == 1)


def test_both_searches_use_the_shared_loop():
    from brdfdiff.precompute.optimize import single_view, stack

    assert issubclass(single_view.OptimizeConfig, AnnealConfig)
    assert issubclass(stack.StackConfig, AnnealConfig)
    assert not hasattr(single_view, "_temperature") and not hasattr(stack, "_propose_scene")
