"""The one simulated-annealing loop of brdfdiff: parallel chains, Metropolis acceptance with a
feasibility rule, geometric cooling and periodic chain synchronisation (HFM16 Section 4).

Both searches use it: :mod:`brdfdiff.precompute.optimize.single_view` (one surface and scene,
ten parameters) and :mod:`brdfdiff.precompute.optimize.stack` (K scenes of one surface, union
coverage).
A search supplies a :class:`Problem` (how to start a chain, propose a move and score what the
renders gave); the loop owns everything else: random streams, budget, acceptance, the best
state, the log, synchronisation.

Rules (the same for every problem):

* chain ``c`` draws from its own PCG64 stream, spawned from the seed (``SeedSequence``), in
  the parent process, so executors and worker counts never change the result;
* temperature of round ``k`` of ``R``: ``T_k = t0 (t_end / t0)^(k / (R - 1))``; proposal step
  ``sigma = max(sigma_min, sigma0 sqrt(T_k / t0))``;
* acceptance of a candidate against the chain's current state: a feasible candidate always
  replaces an infeasible state; an infeasible candidate replaces only an infeasible state with
  a larger violation; between feasible states, Metropolis on the relative change
  ``accept if delta >= 0 or u < exp(delta / (T_k max(|score|, 1e-12)))`` (Kirkpatrick,
  Gelatt, Vecchi 1983), ``u`` drawn after the proposal;
* every ``sync_every`` rounds the best chain's state replaces the worst one's.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from brdfdiff.infra.atomic import write_json_atomic

__all__ = ["AnnealConfig", "Problem", "Annealer", "drive"]


@dataclass(kw_only=True)
class AnnealConfig:
    """What every search has: budget, seed, search image, feasibility and the schedule.

    Attributes
    ----------
    evaluations : int
        Renders in all (the budget).
    seed : int
    width, height : int
        Search image size (pixels).
    max_dark : float
        Feasible: dark fraction <= max_dark (in every view).
    chains : int
        Parallel annealing chains.
    grid : int
        Height-field bound grid of the renderer during the search.
    t0, t_end : float
        First and last temperature (relative score change).
    sigma0, sigma_min : float
        Proposal step in unit coordinates at ``t0``, and its floor.
    sync_every : int
        Rounds between chain synchronisations (0: never).
    """

    evaluations: int
    seed: int = 0
    width: int = 160
    height: int = 120
    max_dark: float = 0.10
    chains: int = 4
    grid: int = 128
    t0: float = 0.05
    t_end: float = 0.0005
    sigma0: float = 0.2
    sigma_min: float = 0.01
    sync_every: int = 25

    def temperature(self, k: int, rounds: int) -> float:
        """Temperature of round ``k`` of ``rounds`` (geometric cooling)."""
        if rounds <= 1:
            return self.t_end
        return self.t0 * (self.t_end / self.t0) ** (k / (rounds - 1))

    def sigma(self, temp: float) -> float:
        """Proposal step at temperature ``temp``."""
        return max(self.sigma_min, self.sigma0 * math.sqrt(temp / self.t0))


class Problem(Protocol):
    """What a search tells the annealer.  A chain state is a dict with at least ``score``
    (to maximise), ``feasible`` (bool) and ``violation`` (>= 0; compared between infeasible
    states)."""

    def rounds(self) -> int:
        """Rounds of the cooling schedule."""

    def propose(self, chain: int, rng: np.random.Generator, current: dict | None,
                sigma: float) -> Any:
        """A move for ``chain`` (``current`` None: its first state); returns a proposal."""

    def tasks(self, proposal) -> list:
        """The render tasks (``brdfdiff.precompute.optimize.evaluation.Task``) a proposal needs."""

    def candidate(self, current: dict | None, proposal, results: list) -> dict:
        """The chain state the proposal leads to, from its tasks' results."""

    def on_evaluated(self, annealer: Annealer, chain: int, round_: int, cand: dict,
                     accepted: bool) -> None:
        """Bookkeeping after each candidate (best state, top list, log row)."""


class Annealer:
    """Run state of one annealing: random streams, chain states, counters (checkpointable).

    Parameters
    ----------
    cfg : AnnealConfig
    problem : Problem
    evaluate : callable
        ``evaluate(task) -> dict``, run through the executor (a picklable module function:
        :func:`brdfdiff.precompute.optimize.evaluation.evaluate`).
    """

    def __init__(self, cfg: AnnealConfig, problem: Problem, evaluate):
        self.cfg = cfg
        self.problem = problem
        self.evaluate = evaluate
        self.exhausted = False
        seqs = np.random.SeedSequence(cfg.seed).spawn(cfg.chains)
        self.rngs = [np.random.Generator(np.random.PCG64(s)) for s in seqs]
        self.chains: list[dict | None] = [None] * cfg.chains
        self.best: Any = None
        self.round = 0
        self.evaluations = 0
        self.log: list = []

    @property
    def done(self) -> bool:
        """The budget is spent (or what is left fits no chain's next move)."""
        return self.exhausted or self.evaluations >= self.cfg.evaluations

    @staticmethod
    def accepts(cand: dict, cur: dict | None, temp: float, coin: float) -> bool:
        """The acceptance rule of the module docstring."""
        if cur is None:
            return True
        if cand["feasible"] and not cur["feasible"]:
            return True
        if not cand["feasible"]:
            return (not cur["feasible"]) and cand["violation"] < cur["violation"]
        delta = cand["score"] - cur["score"]
        scale = max(abs(cur["score"]), 1e-12)
        return delta >= 0 or coin < math.exp(delta / (temp * scale))

    @staticmethod
    def _rank(state: dict) -> tuple:
        return (state["feasible"], state["score"] if state["feasible"] else -state["violation"])

    def step(self, executor) -> None:
        """One round: every chain proposes (while budget remains), the renders run as one
        batch on ``executor``, then each candidate is accepted or not, in chain order."""
        cfg, problem = self.cfg, self.problem
        k = self.round
        temp = cfg.temperature(k, problem.rounds())
        sigma = cfg.sigma(temp)
        budget = cfg.evaluations - self.evaluations
        jobs = []
        for c in range(cfg.chains):
            if budget <= 0:
                break
            proposal = problem.propose(c, self.rngs[c], self.chains[c], sigma)
            coin = float(self.rngs[c].random())
            tasks = problem.tasks(proposal)
            if len(tasks) <= budget:
                jobs.append((c, proposal, tasks, coin))
                budget -= len(tasks)
        if not jobs:
            self.exhausted = True  # what is left of the budget fits no chain's move
            return
        results = executor.map(self.evaluate, [t for job in jobs for t in job[2]])
        pos = 0
        for c, proposal, tasks, coin in jobs:
            res = results[pos:pos + len(tasks)]
            pos += len(tasks)
            cur = self.chains[c]
            cand = problem.candidate(cur, proposal, res)
            self.evaluations += len(tasks)
            accepted = self.accepts(cand, cur, temp, coin)
            if accepted:
                self.chains[c] = cand
            problem.on_evaluated(self, c, k, cand, accepted)
        self.round += 1
        if cfg.sync_every and self.round % cfg.sync_every == 0 and cfg.chains > 1:
            present = [c for c in range(cfg.chains) if self.chains[c] is not None]
            hi = max(present, key=lambda c: self._rank(self.chains[c]))
            lo = min(present, key=lambda c: self._rank(self.chains[c]))
            if hi != lo:
                self.chains[lo] = copy.copy(self.chains[hi])


def drive(run, executor, *, total: int, desc: str, postfix=None, checkpoint=None,
          checkpoint_every: int = 50, stop_after: int | None = None,
          progress: bool = True) -> None:
    """The search driver both searches share: step ``run.annealer`` round by round until its
    budget is spent, timing, progress and checkpoints around each round.

    Parameters
    ----------
    run
        The search's resumable state: ``annealer`` (an :class:`Annealer`), ``elapsed``
        (seconds before this call, updated), ``timeline`` (``[evaluations, elapsed_s]`` per
        round, appended) and ``state()`` (the checkpoint document).
    executor : Executor
        Evaluation seam of :meth:`Annealer.step`.
    total : int
        Evaluation budget (the progress bar's total).
    desc : str
        Progress bar label.
    postfix : callable, optional
        ``postfix(annealer) -> str`` shown after the bar once a best state exists.
    checkpoint : pathlib.Path, optional
        Rewritten atomically (:func:`brdfdiff.infra.atomic.write_json_atomic`, NaN
        allowed) at the end
        of the round that crosses a multiple of ``checkpoint_every`` evaluations, and at the
        end.
    stop_after : int, optional
        Stop (after writing the checkpoint) once this many evaluations are done (tests).
    progress : bool
        A tqdm bar on stderr.
    """
    an = run.annealer
    bar = None
    if progress:
        from tqdm import tqdm  # deferred: tqdm loads only when a progress bar is drawn

        bar = tqdm(total=total, initial=an.evaluations, file=sys.stderr, unit="eval",
                   dynamic_ncols=True, desc=desc)
    t_start = time.perf_counter()
    elapsed0 = run.elapsed
    last_ckpt = an.evaluations
    try:
        while not an.done:
            before = an.evaluations
            an.step(executor)
            run.elapsed = elapsed0 + time.perf_counter() - t_start
            run.timeline.append([an.evaluations, round(run.elapsed, 3)])
            if bar is not None:
                bar.update(an.evaluations - before)
                if an.best and postfix is not None:
                    bar.set_postfix_str(postfix(an), refresh=False)
            if checkpoint is not None and (
                an.done or an.evaluations // checkpoint_every > last_ckpt // checkpoint_every
            ):
                write_json_atomic(checkpoint, run.state(), allow_nan=True)
                last_ckpt = an.evaluations
            if stop_after is not None and an.evaluations >= stop_after:
                break
    finally:
        if bar is not None:
            bar.close()
