"""Simulated annealing of surface and scene parameters for direction coverage (HFM16 Section 4).

The search space of a family is the four surface parameters of the paper (s, R, nr, na; for
surface2/3 the ranges of :data:`brdfdiff.precompute.surfaces.SURFACES`) plus the six scene
parameters (:data:`brdfdiff.precompute.scene.SCENE_RANGES`); sphere and blob have only the six
scene parameters.
``na`` is integer-valued (rounded) so that the surface stays continuous at phi = 0.  Option
flags (surface2 ``hs_scaled``, surface3 ``m2_threshold``) and the sphere/blob radius are held at
the values of the family's shipped baseline recipe.

Design (see ``docs/optimizer.md``):

* Internally a state is a vector ``u`` in the unit cube; :meth:`ParamSpace.values` maps it to
  parameter values that are always inside their ranges (reflection at the bounds, wrap-around
  for the azimuths, rounding for integer dimensions).  :func:`evaluate` re-checks every value
  and raises ``ValueError`` before rendering anything out of range.
* ``chains`` independent annealing chains (seeds spawned from the run seed with
  :class:`numpy.random.SeedSequence`) advance in lock-step rounds; one round evaluates one
  proposal per chain through an :class:`Executor` (``map(fn, items) -> results in order``).
  All random numbers are drawn in the parent, so the result depends on the seed and the number
  of chains, never on the number of worker processes.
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
import functools
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from collections.abc import Callable, Sequence

import numpy as np

from brdfdiff.infra import atomic
from .anneal import AnnealConfig, Annealer, drive
from brdfdiff.tables.direction_table import Recipe
from brdfdiff.precompute.build import build_table
from .coverage import N_ISO_CELLS, N_NODES
from .scene import SCENE_RANGES, Scene
from .surfaces import resolve_surface_params, surface_spec
from brdfdiff.errors import InvalidInput

__all__ = [
    "Dim",
    "ParamSpace",
    "param_space",
    "OBJECTIVES",
    "ISO_OBJECTIVES",
    "Executor",
    "SerialExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "make_executor",
    "OptimizeConfig",
    "OptimizeResult",
    "evaluate",
    "optimize",
    "write_json_atomic",
    "CHECKPOINT_VERSION",
]

CHECKPOINT_VERSION = 1
N_BINS = N_NODES**4

#: Surface parameters that are option flags or fixed sizes, not searched.
FIXED_SURFACE_PARAMS = {"hs_scaled", "m2_threshold", "rho"}
#: Integer-valued parameters (continuity of the surface at phi = 0).
INTEGER_PARAMS = {"na", "m"}
#: Periodic scene parameters (degrees).
PERIODIC_PARAMS = {"phi_v", "phi_i"}
#: Digits kept in every evaluated value (so a recipe reproduces the evaluation exactly).
DIGITS = 5


# ----------------------------------------------------------------------------- search space
@dataclass(frozen=True)
class Dim:
    """One searched parameter: closed range, group (surface or scene) and its kind."""

    name: str
    low: float
    high: float
    group: str
    integer: bool = False
    periodic: bool = False

    def value(self, u: float) -> float:
        """Value for the unit coordinate ``u`` (always inside [low, high])."""
        u = min(max(float(u), 0.0), 1.0)
        v = self.low + u * (self.high - self.low)
        if self.integer:
            v = float(min(max(round(v), math.ceil(self.low)), math.floor(self.high)))
        else:
            v = min(max(round(v, DIGITS), self.low), self.high)
        return v

    def unit(self, v: float) -> float:
        return (float(v) - self.low) / (self.high - self.low)


@dataclass(frozen=True)
class ParamSpace:
    """The searched dimensions of a family plus its fixed surface parameters."""

    family: str
    dims: tuple[Dim, ...]
    fixed: dict

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dims)

    def values(self, u: Sequence[float]) -> tuple[dict, dict]:
        """(surface_params, scene dict) for the unit vector ``u``."""
        surface = dict(self.fixed)
        scene = {}
        for d, x in zip(self.dims, u, strict=True):
            (surface if d.group == "surface" else scene)[d.name] = d.value(x)
        return surface, scene

    def unit(self, surface: dict, scene: dict) -> np.ndarray:
        return np.array(
            [d.unit((surface if d.group == "surface" else scene)[d.name]) for d in self.dims]
        )

    def check(self, surface: dict, scene: dict) -> None:
        """Raise ``ValueError`` naming the first searched value outside its range."""
        for d in self.dims:
            v = (surface if d.group == "surface" else scene).get(d.name)
            if v is None or not math.isfinite(v) or not (d.low <= v <= d.high):
                raise InvalidInput(
                    f"{self.family}: parameter {d.name}={v} outside [{d.low:g}, {d.high:g}]"
                )
            if d.integer and v != round(v):
                raise InvalidInput(f"{self.family}: parameter {d.name}={v} must be an integer")
        resolve_surface_params(self.family, surface)
        Scene(**scene).validate()

    def random_unit(self, rng: np.random.Generator) -> np.ndarray:
        return rng.random(len(self.dims))

    def propose(self, rng: np.random.Generator, u: np.ndarray, sigma: float) -> np.ndarray:
        """Gaussian step on a random subset of the dimensions, reflected (or wrapped) into [0, 1].

        Always draws the same number of random values, whatever the outcome.
        """
        n = len(self.dims)
        pick = rng.random(n) < max(1.0 / n, 0.3)
        pick[rng.integers(n)] = True
        step = rng.normal(0.0, sigma, n)
        out = np.array(u, dtype=np.float64)
        out[pick] += step[pick]
        for k, d in enumerate(self.dims):
            if d.periodic:
                out[k] = out[k] % 1.0
            else:
                x = out[k] % 2.0
                out[k] = 2.0 - x if x > 1.0 else x
        return out


def baseline_recipe(family: str) -> Recipe | None:
    """The shipped paper/baseline recipe of ``family`` (None when absent)."""
    from .recipes import load_recipe, recipes_dir

    path = recipes_dir() / f"{family}.json"
    return load_recipe(path) if path.is_file() else None


@functools.cache
def param_space(family: str) -> ParamSpace:
    """Searched dimensions of ``family``: 4 surface + 6 scene (sphere, blob: 6 scene)."""
    spec = surface_spec(family)
    base = baseline_recipe(family)
    base_params = dict(base.surface_params) if base else {}
    dims = []
    fixed = {}
    for p in spec.params:
        if p.name in FIXED_SURFACE_PARAMS:
            fixed[p.name] = float(base_params.get(p.name, p.default))
            continue
        dims.append(Dim(p.name, p.low, p.high, "surface", integer=p.name in INTEGER_PARAMS))
    for name, (lo, hi) in SCENE_RANGES.items():
        dims.append(Dim(name, lo, hi, "scene", periodic=name in PERIODIC_PARAMS))
    return ParamSpace(family, tuple(dims), fixed)


# ----------------------------------------------------------------------------- objectives
def _score_coverage(hist: np.ndarray) -> float:
    return float(np.count_nonzero(hist)) / hist.size


def _probabilities(hist: np.ndarray) -> np.ndarray:
    h = hist.astype(np.float64).ravel()
    total = h.sum()
    return h / total if total > 0 else np.full(h.size, 0.0)


def _score_variance(hist: np.ndarray) -> float:
    p = _probabilities(hist)
    return -float(np.var(p)) * p.size * p.size  # variance relative to the uniform 1/N


def _score_total_variation(hist: np.ndarray) -> float:
    p = _probabilities(hist)
    return -0.5 * float(np.abs(p - 1.0 / p.size).sum())


def _score_hellinger(hist: np.ndarray) -> float:
    p = _probabilities(hist)
    bc = float(np.sqrt(p / p.size).sum())
    return -math.sqrt(max(0.0, 1.0 - bc))


def _score_iso_coverage(hist: np.ndarray) -> float:
    # the occupied share of the 1,183 reachable cells (the (13, 13, 13) array also holds the
    # 1,014 cells with theta_lo > theta_hi, which stay empty)
    return float(np.count_nonzero(hist)) / N_ISO_CELLS


#: Objective name -> score to MAXIMISE.  ``coverage`` (alias ``4d``), ``variance``,
#: ``total-variation`` and ``hellinger`` score the (13,13,13,13) onion histogram of the full
#: 4D domain; ``iso`` scores the (13,13,13) ``iso_histogram``: coverage_iso, the occupied share
#: of the 1,183 cells of the isotropic domain (:mod:`brdfdiff.precompute.coverage`), the
#: coverage that counts for isotropic materials.
OBJECTIVES: dict[str, Callable[[np.ndarray], float]] = {
    "coverage": _score_coverage,
    "4d": _score_coverage,
    "iso": _score_iso_coverage,
    "variance": _score_variance,
    "total-variation": _score_total_variation,
    "hellinger": _score_hellinger,
}
#: The objectives scored on the isotropic domain's histogram.
ISO_OBJECTIVES = frozenset({"iso"})


# ----------------------------------------------------------------------------- execution seam
# The one execution seam (serial, local processes, Dask) lives in
# brdfdiff.infra.executors; these
# names are re-exported for existing callers.  evaluate() is pure, so a task rerun after a lost
# worker gives the same result, and every random number is drawn in the parent.
from brdfdiff.infra.executors import (
    DaskExecutor,
    Executor,
    ProcessExecutor,
    SerialExecutor,
    make_executor,
)


# ----------------------------------------------------------------------------- one evaluation
@dataclass(frozen=True)
class Task:
    """One evaluation: picklable, self-contained."""

    family: str
    surface_params: dict
    scene: dict
    width: int
    height: int
    objective: str = "coverage"
    grid: int = 128
    fov_deg: float = 50.0
    want_bins: bool = False
    tangent_field: str = "radial"


def evaluate(task: Task) -> dict:
    """Render one candidate at the task size and score it.

    Raises
    ------
    ValueError
        Before rendering, when any searched parameter lies outside its range.
    """
    space = param_space(task.family)
    space.check(task.surface_params, task.scene)
    recipe = Recipe("candidate", task.family, dict(task.surface_params), Scene(**task.scene),
                    task.width, task.height, tangent_field=task.tangent_field,
                    fov_deg=task.fov_deg)
    table = build_table(recipe, grid=task.grid)
    hist = table.iso_histogram if task.objective in ISO_OBJECTIVES else table.onion_histogram
    out = {
        "score": OBJECTIVES[task.objective](hist),
        "coverage": table.coverage_4d,
        "coverage_iso": table.coverage_iso,
        "dark": table.dark_fraction,
    }
    if task.want_bins:
        img = table.image
        lit = img.mask == 1
        if task.objective in ISO_OBJECTIVES:  # flat cells of the isotropic domain
            out["bins"] = np.flatnonzero(table.iso_histogram).astype(np.int32)
        else:
            out["bins"] = np.unique(img.onion_bin[lit]).astype(np.int32)
        d = img.hd_bin[lit] % 90  # 1-degree theta_d bins (hd_bin = 90 theta_h + theta_d)
        out["theta_d"] = [int(d.min()), int(d.max())] if d.size else None
    return out


# ----------------------------------------------------------------------------- annealing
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
        from brdfdiff.precompute.frames import TANGENT_FIELDS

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


def write_json_atomic(path: str | os.PathLike, data: Any, indent: int | None = None) -> Path:
    """Write a checkpoint or log as JSON (compact by default; ``-inf`` scores allowed) with
    :func:`brdfdiff.infra.atomic.write_json_atomic`."""
    return atomic.write_json_atomic(path, data, indent=indent, allow_nan=True)


def read_checkpoint(path: Path | None) -> dict | None:
    """The state in checkpoint ``path`` (None when there is none), for a resume; removes the
    temporary file a run killed while writing leaves (the checkpoint itself is whole: atomic
    rename).  ``ValueError`` naming the file when it is not valid JSON."""
    if path is None or not path.is_file():
        return None
    try:
        state = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"{path}: checkpoint is not valid JSON ({exc.msg})") from None
    for stale in path.parent.glob(f".{path.name}.*.tmp"):
        stale.unlink(missing_ok=True)
    return state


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
    executor : Executor, optional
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


def output_dirs(out: str | os.PathLike | None) -> tuple[Path, Path, Path]:
    """(recipe, table, log) directories of a search, created and checked writable.

    ``out`` given: all three are ``out``.  Otherwise the user's recipe directory
    (:func:`brdfdiff.precompute.recipes.user_recipes_dir`), the table directory and its
    ``optimize-logs/``; never the installed package.

    Raises
    ------
    ValueError
        A directory cannot be created or is not writable (named).
    """
    from .recipes import tables_dir, user_recipes_dir

    if out:
        dirs = (Path(out),) * 3
    else:
        dirs = (user_recipes_dir(), tables_dir(), tables_dir() / "optimize-logs")
    for d in dirs:
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InvalidInput(f"{d}: cannot create output directory ({exc.strerror})") from None
        if not os.access(d, os.W_OK):
            raise InvalidInput(f"{d}: output directory is not writable")
    return dirs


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
        See :func:`output_dirs`.
    workers, scheduler
        Executor (:func:`make_executor`); never change the result.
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
    from brdfdiff.tables.naming import table_file_name
    from brdfdiff.tables.schema import write_table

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
    rpath = write_json_atomic(recipe_dir / f"{name}.json", recipe.to_json(), indent=2)
    tpath = write_table(table_dir / table_file_name(name, recipe.width, recipe.height), table)
    log = result.log_json()
    log["recipe"] = recipe.to_json()
    log["recipe_size_coverage_4d"] = table.coverage_4d
    log["recipe_size_coverage_iso"] = table.coverage_iso
    log["recipe_size_dark_fraction"] = table.dark_fraction
    log["workers"] = n_workers
    log["scheduler"] = scheduler
    lpath = write_json_atomic(log_dir / f"{name}.log.json", log)
    return {"result": result, "recipe": recipe, "table": table, "build_s": build_s,
            "workers": n_workers, "recipe_path": rpath, "table_path": tpath,
            "log_path": lpath}
