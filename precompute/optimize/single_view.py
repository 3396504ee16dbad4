"""The single-view search (HFM16 Section 4): simulated annealing of one surface and scene for
direction coverage, and ``brdfdiff tables optimize``'s run that saves its recipe, table and log.

Design (see ``docs/optimizer.md``):

* A chain state is a point of the family's search space
  (:func:`~brdfdiff.precompute.optimize.space.param_space`, a vector ``u`` in the unit cube);
  :func:`~brdfdiff.precompute.optimize.evaluation.evaluate` re-checks every value and raises
  ``ValueError`` before rendering anything out of range.
* ``chains`` independent annealing chains (seeds spawned from the run seed with
  :class:`numpy.random.SeedSequence`) advance in lock-step rounds
  (:class:`~brdfdiff.precompute.anneal.Annealer`); one round evaluates one proposal per chain
  through an executor (:mod:`brdfdiff.infra.executors`: ``map(fn, items) -> results in
  order``).  All random numbers are drawn in the parent, so the result depends on the seed and
  the number of chains, never on the number of worker processes.
* Every ``sync_every`` rounds the chain with the worst current state jumps to the global best
  (deterministic).
* Constraint: a state with ``dark_fraction > max_dark`` is infeasible.  Infeasible proposals are
  rejected from a feasible state; an infeasible chain accepts any proposal with less dark.  The
  reported best is only ever updated by feasible states.
* A checkpoint (JSON, written atomically) holds the complete state: every chain's RNG state
  (``bit_generator.state``), current point and score, the best, counters, the log and the
  elapsed time.  A run restarted from it continues exactly as the uninterrupted run would.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.atomic import write_json_atomic
from brdfdiff.infra.executors import SerialExecutor, make_executor
from brdfdiff.precompute.anneal import AnnealConfig, Annealer, drive
from brdfdiff.precompute.build import build_table
from brdfdiff.precompute.frames import TANGENT_FIELDS
from brdfdiff.precompute.scene import Scene
from brdfdiff.precompute.surfaces import surface_spec
from brdfdiff.tables.direction_table import Recipe
from brdfdiff.tables.naming import table_file_name
from brdfdiff.tables.schema import write_table

from .checkpoints import CHECKPOINT_VERSION, read_checkpoint
from .evaluation import Task, evaluate
from .objectives import OBJECTIVES
from .outputs import output_dirs
from .space import baseline_recipe, param_space

__all__ = [
    "OptimizeConfig",
    "OptimizeResult",
    "TRACE_FIELDS",
    "optimize",
    "rerank",
    "best_recipe",
    "search_and_save",
]


@dataclass(kw_only=True)
class OptimizeConfig(AnnealConfig):
    """Everything that determines the result of a run (workers does not): the annealing
    settings of :class:`~brdfdiff.precompute.anneal.AnnealConfig` plus the family, the
    objective and where the chains start."""

    family: str
    objective: str = "coverage"
    start: str = "baseline"
    fov_deg: float = 50.0
    keep_top: int = 8
    tangent_field: str = "radial"

    def validate(self) -> None:
        surface_spec(self.family)
        if self.evaluations < 1:
            raise InvalidInput(f"evaluations must be >= 1, got {self.evaluations}")
        if self.objective not in OBJECTIVES:
            raise InvalidInput(
                f"objective {self.objective!r} not one of {', '.join(OBJECTIVES)}"
            )
        if not (0.0 <= self.max_dark <= 1.0):
            raise InvalidInput(f"max_dark={self.max_dark} outside [0, 1]")
        if not (math.isfinite(self.fov_deg) and 1.0 <= self.fov_deg <= 120.0):
            raise InvalidInput(f"fov_deg={self.fov_deg} outside [1, 120]")
        if self.chains < 1:
            raise InvalidInput(f"chains must be >= 1, got {self.chains}")
        if self.width < 1 or self.height < 1:
            raise InvalidInput("width and height must be positive")
        if self.start not in ("baseline", "random"):
            raise InvalidInput(f"start {self.start!r} not one of baseline, random")
        if self.tangent_field not in TANGENT_FIELDS:
            raise InvalidInput(f"tangent_field {self.tangent_field!r} not one of "
                             f"{', '.join(TANGENT_FIELDS)}")

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        if d["tangent_field"] == "radial":  # checkpoints written before the field existed
            del d["tangent_field"]
        return d


@dataclass
class OptimizeResult:
    config: OptimizeConfig
    best: dict | None  # {"surface_params", "scene", "score", "coverage", "dark", "evaluation"}
    evaluations: int
    log: list
    wall_s: float
    resumed: bool = False
    top: list = field(default_factory=list)
    rerank: list | None = None
    timeline: list = field(default_factory=list)  # [evaluations, elapsed_s] per round

    @property
    def evals_per_s(self) -> float:
        return self.evaluations / self.wall_s if self.wall_s > 0 else float("nan")

    def fingerprint(self) -> dict:
        """The deterministic part of the result (no wall times)."""
        return {"best": self.best, "evaluations": self.evaluations, "log": self.log,
                "top": self.top}

    def log_json(self) -> dict:
        return {
            "config": self.config.to_json(),
            "best": self.best,
            "evaluations": self.evaluations,
            "wall_s": self.wall_s,
            "evals_per_s": self.evals_per_s,
            "resumed": self.resumed,
            "top": self.top,
            "rerank": self.rerank,
            "trace_fields": TRACE_FIELDS,
            "trace": self.log,
            "timeline_fields": ["evaluations", "elapsed_s"],
            "timeline": self.timeline,
        }


#: Columns of one log (trace) row: one row per evaluation.
TRACE_FIELDS = ["evaluation", "chain", "round", "score", "coverage", "dark", "accepted",
                "best_score", "best_coverage"]


class _SingleView:
    """The :class:`~brdfdiff.precompute.anneal.Problem` of a single-view search: one render
    per move; a chain state is one candidate (its unit vector ``u``, parameters and scores)."""

    def __init__(self, cfg: OptimizeConfig):
        self.cfg = cfg
        self.space = param_space(cfg.family)
        self.top: list = []  # the keep_top best distinct feasible evaluations

    def rounds(self) -> int:
        return math.ceil(self.cfg.evaluations / self.cfg.chains)

    def _initial_unit(self, c: int, rng) -> np.ndarray:
        u = self.space.random_unit(rng)  # always drawn, so chain 0's stream matches others'
        if c == 0 and self.cfg.start == "baseline":
            base = baseline_recipe(self.cfg.family)
            if base is not None:
                try:
                    scene = base.scene.to_json()
                    self.space.check(dict(base.surface_params), scene)
                    u = self.space.unit(dict(base.surface_params), scene)
                except ValueError:
                    pass
        return u

    def propose(self, c, rng, current, sigma):
        if current is None:
            return self._initial_unit(c, rng)
        return self.space.propose(rng, np.array(current["u"]), sigma)

    def tasks(self, u) -> list[Task]:
        surface, scene = self.space.values(u)
        c = self.cfg
        return [Task(c.family, surface, scene, c.width, c.height, c.objective, c.grid,
                     c.fov_deg, tangent_field=c.tangent_field)]

    def candidate(self, current, u, results) -> dict:
        (res,) = results
        surface, scene = self.space.values(u)
        dark = float(res["dark"])
        return {"u": [float(x) for x in u], "surface_params": surface, "scene": scene,
                "score": float(res["score"]), "coverage": float(res["coverage"]),
                # an evaluation function of the caller's own may not report it
                "coverage_iso": (None if res.get("coverage_iso") is None
                                 else float(res["coverage_iso"])),
                "dark": dark, "feasible": bool(dark <= self.cfg.max_dark), "violation": dark}

    def _keep(self, cand: dict, evaluation: int) -> None:
        entry = {kk: cand[kk] for kk in _KEPT if kk in cand}
        entry["evaluation"] = evaluation
        for t in self.top:
            if t["surface_params"] == entry["surface_params"] and t["scene"] == entry["scene"]:
                return
        self.top.append(entry)
        self.top.sort(key=lambda t: (-t["score"], t["evaluation"]))
        del self.top[self.cfg.keep_top:]

    def on_evaluated(self, an: Annealer, c, k, cand, accepted) -> None:
        if cand["feasible"] and (an.best is None or cand["score"] > an.best["score"]):
            an.best = {kk: cand[kk] for kk in _KEPT if kk in cand}
            an.best["evaluation"] = an.evaluations
        if cand["feasible"] and self.cfg.keep_top > 0:
            self._keep(cand, an.evaluations)
        b = an.best
        an.log.append([
            an.evaluations, c, k, cand["score"], cand["coverage"], cand["dark"],
            bool(accepted), b["score"] if b else None, b["coverage"] if b else None,
        ])


#: What the best and the kept candidates record.
_KEPT = ("surface_params", "scene", "score", "coverage", "coverage_iso", "dark")


class _Run:
    """Mutable state of one single-view annealing run (what the checkpoint holds)."""

    def __init__(self, cfg: OptimizeConfig):
        self.cfg = cfg
        self.problem = _SingleView(cfg)
        self.annealer = Annealer(cfg, self.problem, evaluate)
        self.elapsed = 0.0
        self.timeline: list = []  # [evaluations, elapsed_s] after each round (not compared)

    @property
    def evaluations(self) -> int:
        return self.annealer.evaluations

    @property
    def best(self):
        return self.annealer.best

    # -- checkpoint
    def state(self) -> dict:
        an = self.annealer
        return {
            "version": CHECKPOINT_VERSION,
            "config": self.cfg.to_json(),
            "rng": [r.bit_generator.state for r in an.rngs],
            "chains": an.chains,
            "best": an.best,
            "round": an.round,
            "evaluations": an.evaluations,
            "log": an.log,
            "top": self.problem.top,
            "elapsed_s": self.elapsed,
            "timeline": self.timeline,
        }

    def restore(self, state: dict) -> None:
        if state.get("version") != CHECKPOINT_VERSION:
            raise InvalidInput(f"checkpoint version {state.get('version')} is not supported")
        mine = self.cfg.to_json()
        for k, v in mine.items():
            if state["config"].get(k) != v:
                raise InvalidInput(
                    f"checkpoint was written for {k}={state['config'].get(k)!r}, "
                    f"this run has {k}={v!r}"
                )
        an = self.annealer
        for r, s in zip(an.rngs, state["rng"], strict=True):
            r.bit_generator.state = s
        # states written before the shared annealer lack "violation" (= dark for this search)
        an.chains = [None if ch is None else {"violation": ch["dark"], **ch}
                     for ch in state["chains"]]
        an.best = state["best"]
        an.round = int(state["round"])
        an.evaluations = int(state["evaluations"])
        an.log = state["log"]
        self.problem.top = state["top"]
        self.elapsed = float(state["elapsed_s"])
        self.timeline = state.get("timeline", [])

    def step(self, executor) -> None:
        self.annealer.step(executor)


def optimize(
    cfg: OptimizeConfig,
    executor=None,
    checkpoint: str | os.PathLike | None = None,
    checkpoint_every: int = 50,
    progress: bool = True,
    stop_after: int | None = None,
) -> OptimizeResult:
    """Run (or resume from ``checkpoint``) the annealing described by ``cfg``.

    Parameters
    ----------
    executor : brdfdiff.infra.executors.Executor, optional
        Evaluation seam (default in-process).  Does not influence the result.
    checkpoint : path, optional
        Resumed from when it exists; rewritten atomically every ``checkpoint_every``
        evaluations (at the end of the round that reaches the multiple) and at the end.
    stop_after : int, optional
        Stop (after writing the checkpoint) once this many evaluations are done (tests).
    """
    cfg.validate()
    run = _Run(cfg)
    resumed = False
    ckpt = Path(checkpoint) if checkpoint else None
    state = read_checkpoint(ckpt)
    if state is not None:
        run.restore(state)
        resumed = True
    own = executor is None
    executor = executor or SerialExecutor()

    def postfix(an) -> str:
        return f"best {100 * an.best['coverage']:.2f} % dark {an.best['dark']:.3f}"

    try:
        drive(run, executor, total=cfg.evaluations, desc=f"optimize {cfg.family}",
              postfix=postfix, checkpoint=ckpt, checkpoint_every=checkpoint_every,
              stop_after=stop_after, progress=progress)
    finally:
        if own:
            executor.close()
    return OptimizeResult(cfg, run.best, run.evaluations, run.annealer.log, run.elapsed,
                          resumed, top=run.problem.top, timeline=run.timeline)


def rerank(result: OptimizeResult, width: int, height: int, executor=None,
           grid: int = 256) -> OptimizeResult:
    """Re-evaluate the kept best candidates at ``width`` x ``height`` and pick the best there.

    Coverage grows with the pixel count and the ranking at the small search size is not
    exactly the ranking at the recipe size; this deterministic step (no random numbers) makes
    ``result.best`` the candidate with the best objective at the larger size among those that
    stay feasible there.  ``result.rerank`` records every re-evaluation.
    """
    if not result.top:
        return result
    c = result.config
    executor = executor or SerialExecutor()
    tasks = [Task(c.family, t["surface_params"], t["scene"], width, height, c.objective, grid,
                  c.fov_deg, tangent_field=c.tangent_field) for t in result.top]
    out = executor.map(evaluate, tasks)
    rows = []
    best = None
    for t, r in zip(result.top, out, strict=True):
        row = {"evaluation": t["evaluation"], "search_score": t["score"],
               "score": float(r["score"]), "coverage": float(r["coverage"]),
               "coverage_iso": float(r["coverage_iso"]),
               "dark": float(r["dark"]), "width": width, "height": height}
        rows.append(row)
        if r["dark"] <= c.max_dark and (best is None or r["score"] > best[0]["score"]):
            best = (row, t)
    result.rerank = rows
    if best is not None:
        row, t = best
        result.best = {**{k: t[k] for k in ("surface_params", "scene", "evaluation")},
                       "score": t["score"], "coverage": t["coverage"], "dark": t["dark"],
                       **({"coverage_iso": t["coverage_iso"]} if "coverage_iso" in t else {}),
                       "rerank": {k: row[k] for k in ("score", "coverage", "coverage_iso",
                                                     "dark", "width", "height")}}
    return result


def best_recipe(result: OptimizeResult, name: str, width: int = 640, height: int = 480,
                description: str | None = None) -> Recipe:
    """The best feasible point of ``result`` as a recipe (``ValueError`` when none is)."""
    if result.best is None:
        raise InvalidInput(
            f"no evaluated point satisfied dark <= {result.config.max_dark:g}; "
            "try more evaluations or a larger --max-dark"
        )
    c = result.config
    b = result.best
    desc = description or (
        f"tables optimize --family {c.family} --evaluations {c.evaluations} --seed {c.seed} "
        f"--width {c.width} --height {c.height} --objective {c.objective} "
        f"--max-dark {c.max_dark:g}"
        + ("" if c.start == "baseline" else f" --start {c.start}")
        + ("" if c.fov_deg == 50.0 else f" --fov {c.fov_deg:g}")
        + ("" if c.tangent_field == "radial" else f" --tangent-field {c.tangent_field}")
        + f"; coverage_4d {100 * b['coverage']:.2f} %"
        + ("" if b.get("coverage_iso") is None else
           f", coverage_iso {100 * b['coverage_iso']:.2f} %")
        + f" at {c.width}x{c.height}"
    )
    recipe = Recipe(name, c.family, dict(b["surface_params"]), Scene(**b["scene"]), width,
                    height, tangent_field=c.tangent_field, fov_deg=c.fov_deg, description=desc)
    recipe.validate()
    return recipe


def search_and_save(cfg: OptimizeConfig, name: str, out=None, *, workers=None,
                    scheduler=None, checkpoint=None, checkpoint_every: int = 50,
                    progress: bool = True, rerank_top: int = 8, rerank_size=None,
                    recipe_size=(640, 480)) -> dict:
    """Run a search (``brdfdiff tables optimize``) and write its recipe, table and log.

    Parameters
    ----------
    cfg : OptimizeConfig
    name : str
        Recipe name.
    out : path, optional
        See :func:`~brdfdiff.precompute.optimize.outputs.output_dirs`.
    workers, scheduler
        Executor (:func:`brdfdiff.infra.executors.make_executor`); never change the result.
    checkpoint, checkpoint_every, progress
        As for :func:`optimize`.
    rerank_top : int
        Re-evaluate the best ``rerank_top`` candidates at ``rerank_size`` (0: off).
    rerank_size, recipe_size : (int, int)
        Re-evaluation size (default ``recipe_size``) and the recipe's size.

    Returns
    -------
    dict
        ``result`` (:class:`OptimizeResult`), ``recipe``, ``table`` (at recipe size),
        ``build_s``, ``workers`` and the ``recipe_path``, ``table_path``, ``log_path`` written.
    """
    recipe_dir, table_dir, log_dir = output_dirs(out)
    cfg.validate()
    with make_executor(workers, scheduler=scheduler) as ex:
        n_workers = getattr(ex, "workers", 1)
        result = optimize(cfg, ex, checkpoint=checkpoint, checkpoint_every=checkpoint_every,
                          progress=progress)
        if rerank_top > 0:
            rw, rh = rerank_size or recipe_size
            rerank(result, rw, rh, ex)
    recipe = best_recipe(result, name, *recipe_size)
    t0 = time.perf_counter()
    table = build_table(recipe)
    build_s = time.perf_counter() - t0
    rpath = write_json_atomic(recipe_dir / f"{name}.json", recipe.to_json(), indent=2,
                              allow_nan=True)
    tpath = write_table(table_dir / table_file_name(name, recipe.width, recipe.height), table)
    log = result.log_json()
    log["recipe"] = recipe.to_json()
    log["recipe_size_coverage_4d"] = table.coverage_4d
    log["recipe_size_coverage_iso"] = table.coverage_iso
    log["recipe_size_dark_fraction"] = table.dark_fraction
    log["workers"] = n_workers
    log["scheduler"] = scheduler
    lpath = write_json_atomic(log_dir / f"{name}.log.json", log, indent=None, allow_nan=True)
    return {"result": result, "recipe": recipe, "table": table, "build_s": build_s,
            "workers": n_workers, "recipe_path": rpath, "table_path": tpath,
            "log_path": lpath}
