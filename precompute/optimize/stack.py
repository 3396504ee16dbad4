"""View stacks (HFM16 Section 9, image sequences): K (camera, light) configurations of one surface.

:func:`optimize_stack` anneals the K scenes jointly so that the union of the K images' onion
bins (``DirectionImage.onion_bin`` of the lit pixels) covers the most of the 13^4 bins (or,
with ``objective="iso"``, the union of their ``iso_histogram`` cells the most of the 1,183
cells of the isotropic domain), every view keeping ``dark_fraction <= max_dark``.  It uses the
same execution seam, chains and acceptance rules as the single-view search of
:mod:`brdfdiff.precompute.optimize.single_view` (the one annealing loop of
:mod:`brdfdiff.precompute.anneal`); one proposal moves one view, so each evaluation renders one
image.  A search is resumable from its checkpoint, as the single-view search is.

:mod:`brdfdiff.tables.stackfile` stores and loads the stacked table form documented in
``tables/FORMAT.md`` ("Stacked tables").
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.atomic import write_json_atomic
from brdfdiff.infra.executors import SerialExecutor, make_executor
from brdfdiff.precompute.anneal import AnnealConfig, Annealer, drive
from brdfdiff.precompute.build import build_table
from brdfdiff.precompute.coverage import N_ISO_CELLS
from brdfdiff.precompute.recipes import StackRecipe
from brdfdiff.precompute.scene import SCENE_RANGES, Scene
from brdfdiff.tables.direction_table import Recipe
from brdfdiff.tables.naming import table_file_name
from brdfdiff.tables.stackfile import (
    iso_union_coverage,
    stack_coverage,
    union_count,
    write_stack,
)

from .checkpoints import CHECKPOINT_VERSION, read_checkpoint
from .evaluation import Task, evaluate
from .objectives import ISO_OBJECTIVES, N_BINS
from .outputs import output_dirs
from .space import PERIODIC_PARAMS, Dim, ParamSpace, param_space

__all__ = [
    "StackConfig",
    "StackResult",
    "optimize_stack",
    "stack_search_and_save",
]

_SCENE_DIMS = tuple(
    Dim(n, lo, hi, "scene", periodic=n in PERIODIC_PARAMS) for n, (lo, hi) in SCENE_RANGES.items()
)


@dataclass(kw_only=True)
class StackConfig(AnnealConfig):
    """A stack search: the annealing settings of
    :class:`~brdfdiff.precompute.anneal.AnnealConfig`, the surface (from ``base``), the number
    of views K and two options.

    Attributes
    ----------
    per_view_surface : bool
        Each view also searches the surface parameters of the base's family (HFM16's surface
        parameters, ranges of :func:`~brdfdiff.precompute.optimize.space.param_space`), so a
        view may show a gentler or steeper surface than the others; otherwise every view shows
        the base's surface.
    theta_d_span : (float, float) or None
        Feasible only if the stack's lit pixels reach theta_d below the first value and at or
        above the second (degrees; 1-degree bins of ``hd_bin``); a stack short of it carries
        the missing degrees / 90 as its violation.
    start : list of dict, optional
        Every chain's first state: K views ``{"scene": {...}, "surface_params": {...}}``
        (a stack recipe's views), e.g. to refine a stack found at a small size at the recipe
        size with a low temperature; otherwise chain 0 starts from ``base`` and the others at
        random points.
    objective : {"coverage", "4d", "iso"}
        The union coverage maximised: of the 13^4 onion cells (``coverage``, alias ``4d``) or
        of the 1,183 cells of the isotropic domain (``iso``).
    """

    base: Recipe
    views: int
    per_view_surface: bool = False
    theta_d_span: tuple[float, float] | None = None
    start: list[dict] | None = None
    objective: str = "coverage"

    @property
    def iso(self) -> bool:
        """True when the search maximises the isotropic domain's union coverage."""
        return self.objective in ISO_OBJECTIVES

    def validate_objective(self) -> None:
        if self.objective not in ("coverage", "4d", "iso"):
            raise InvalidInput(f"objective {self.objective!r}: a stack search maximises union "
                             "coverage, one of coverage (4d) or iso")

    def to_json(self) -> dict:
        d = dataclasses.asdict(self)
        d["base"] = self.base.to_json()
        for key, off in (("per_view_surface", False), ("theta_d_span", None), ("start", None),
                         ("objective", "coverage")):
            if d[key] == off:  # as written before the option existed (checkpoints)
                del d[key]
        if "theta_d_span" in d:
            d["theta_d_span"] = [float(v) for v in d["theta_d_span"]]
        return d


@dataclass
class StackResult:
    config: StackConfig
    scenes: list[dict]  # best K scenes
    coverage_union: float  # at the search size, of the objective's domain
    per_view: list[dict]  # coverage, dark (and theta_d range) of each best view, search size
    evaluations: int
    log: list
    wall_s: float
    timeline: list = dataclasses.field(default_factory=list)  # [evaluations, elapsed_s]
    surfaces: list[dict] = dataclasses.field(default_factory=list)  # surface params per view

    @property
    def evals_per_s(self) -> float:
        return self.evaluations / self.wall_s if self.wall_s > 0 else float("nan")

    def recipes(self, name: str, width: int = 640, height: int = 480) -> list[Recipe]:
        b = self.config.base
        surfaces = self.surfaces or [dict(b.surface_params)] * len(self.scenes)
        return [
            Recipe(f"{name}-view{k}", b.surface, dict(sp), Scene(**s), width,
                   height, b.tangent_field, b.fov_deg,
                   f"view {k} of stack {name} ({len(self.scenes)} views)")
            for k, (s, sp) in enumerate(zip(self.scenes, surfaces, strict=True))
        ]


def _span_shortfall(views, span) -> float:
    """Degrees by which the views' lit theta_d range misses ``span`` (0 when it is met)."""
    if span is None:
        return 0.0
    ranges = [v["theta_d"] for v in views if v.get("theta_d")]
    if not ranges:
        return float(span[1] - span[0])
    lo = min(r[0] for r in ranges)  # lowest 1-degree bin: theta_d in [lo, lo + 1)
    hi = max(r[1] for r in ranges)  # highest bin
    return max(0.0, lo + 1.0 - span[0]) + max(0.0, span[1] - hi)


class _Stack:
    """The :class:`~brdfdiff.precompute.anneal.Problem` of a stack search: a chain state is K
    views; its first move renders all K, every later move re-renders one view."""

    def __init__(self, cfg: StackConfig):
        self.cfg = cfg
        b = cfg.base
        # the searched dimensions of one view: the scene, and with per-view surfaces the
        # family's surface parameters too (space.param_space); the moves, the unit cube
        # and its values are ParamSpace's, as in a single-view search
        if cfg.per_view_surface:
            self.space = param_space(b.surface)
        else:
            self.space = ParamSpace(b.surface, _SCENE_DIMS, dict(b.surface_params))
        self.dims = self.space.dims
        self.base_u = self._unit({"scene": b.scene.to_json(),
                                  "surface_params": dict(b.surface_params)})

    def values(self, u) -> tuple[dict, dict]:
        """(surface parameters, scene) of one view's unit vector."""
        return self.space.values(u)

    def rounds(self) -> int:
        cfg = self.cfg
        return math.ceil((cfg.evaluations - cfg.views * cfg.chains) / cfg.chains) + 1

    def propose(self, c, rng, current, sigma):
        K = self.cfg.views
        if current is None:
            units = [rng.random(len(self.dims)) for _ in range(K)]
            if self.cfg.start is not None:  # every chain from the given stack
                return None, [self._unit(v) for v in self.cfg.start]
            if c == 0:  # the base scene turned about z by 360 k / K degrees
                for j in range(K):
                    u = self.base_u.copy()
                    for i, d in enumerate(self.dims):
                        if d.periodic:
                            u[i] = (u[i] + j / K) % 1.0
                    units[j] = u
                if self.cfg.theta_d_span is not None:
                    self._seed_span(units)
            return None, units
        j = int(rng.integers(K))
        return j, [self.space.propose(rng, current["views"][j]["u"], sigma)]

    def _unit(self, view: dict) -> np.ndarray:
        """Unit vector of one given view (``{"scene", "surface_params"}``)."""
        surface = {**self.space.fixed, **view.get("surface_params", {})}
        return self.space.unit(surface, view["scene"])

    def _seed_span(self, units) -> None:
        """Chain 0 under a theta_d span: its first view looks along the light (the light on
        the camera's line: theta_d near 0) and, with per-view surfaces, its last one shows the
        family's gentlest surface between a grazing camera and a grazing light opposite it
        (theta_d above 80 with no shadows); the chain then anneals from there."""
        idx = {d.name: i for i, d in enumerate(self.dims)}
        retro = units[0]
        retro[idx["theta_i"]] = retro[idx["theta_v"]]
        retro[idx["phi_i"]] = retro[idx["phi_v"]]
        if not self.cfg.per_view_surface or len(units) < 2:
            return
        gentle = units[-1]
        for d in self.dims:
            if d.group == "surface":
                # smallest amplitude and frequency, flattest cap, no hemisphere
                gentle[idx[d.name]] = 1.0 if d.name == "R" else 0.0
        for name, value in (("theta_v", 80.0), ("theta_i", 80.0)):
            gentle[idx[name]] = self.dims[idx[name]].unit(value)
        gentle[idx["phi_i"]] = (gentle[idx["phi_v"]] + 0.5) % 1.0

    def tasks(self, proposal) -> list[Task]:
        b, cfg = self.cfg.base, self.cfg
        tasks = []
        for u in proposal[1]:
            surface, scene = self.values(u)
            tasks.append(Task(b.surface, surface, scene, cfg.width, cfg.height,
                              "iso" if cfg.iso else "coverage",
                              cfg.grid, b.fov_deg, want_bins=True,
                              tangent_field=b.tangent_field))
        return tasks

    def candidate(self, current, proposal, results) -> dict:
        j, units = proposal
        new = []
        for u, r in zip(units, results, strict=True):
            surface, scene = self.values(u)
            view = {"u": u, "scene": scene, "bins": r["bins"], "dark": r["dark"],
                    "coverage": r["coverage"], "coverage_iso": r.get("coverage_iso")}
            if self.cfg.per_view_surface:
                view["surface"] = surface
            if self.cfg.theta_d_span is not None:
                view["theta_d"] = r.get("theta_d")
            new.append(view)
        if j is None:
            views = new
        else:
            views = list(current["views"])
            views[j] = new[0]
        max_dark = self.cfg.max_dark
        short = _span_shortfall(views, self.cfg.theta_d_span)
        cells = N_ISO_CELLS if self.cfg.iso else N_BINS
        return {"views": views,
                "score": union_count([v["bins"] for v in views]) / cells,
                "feasible": all(v["dark"] <= max_dark for v in views) and short == 0.0,
                "violation": sum(max(0.0, v["dark"] - max_dark) for v in views)
                + short / 90.0}

    def on_evaluated(self, an: Annealer, c, k, cand, accepted) -> None:
        if cand["feasible"] and (an.best is None or cand["score"] > an.best[0]):
            an.best = (cand["score"], [dict(v) for v in cand["views"]])
        an.log.append([an.evaluations, c, k, cand["score"], bool(cand["feasible"]),
                       bool(accepted), an.best[0] if an.best else None])


class _StackRun:
    """Mutable state of one stack search: what its checkpoint holds."""

    def __init__(self, cfg: StackConfig):
        self.cfg = cfg
        self.annealer = Annealer(cfg, _Stack(cfg), evaluate)
        self.elapsed = 0.0
        self.timeline: list = []  # [evaluations, elapsed_s] after each round (not compared)

    @staticmethod
    def _views_json(views) -> list:
        return [{**v, "u": [float(x) for x in v["u"]], "bins": np.asarray(v["bins"]).tolist()}
                for v in views]

    @staticmethod
    def _views_from_json(views) -> list:
        return [{**v, "u": np.array(v["u"], np.float64), "bins": np.array(v["bins"], np.int32),
                 "dark": float(v["dark"]), "coverage": float(v["coverage"]),
                 **({"coverage_iso": float(v["coverage_iso"])} if "coverage_iso" in v else {})}
                for v in views]

    def state(self) -> dict:
        an = self.annealer
        chains = [None if ch is None else {**ch, "views": self._views_json(ch["views"])}
                  for ch in an.chains]
        best = None if an.best is None else [an.best[0], self._views_json(an.best[1])]
        return {"version": CHECKPOINT_VERSION, "kind": "stack", "config": self.cfg.to_json(),
                "rng": [r.bit_generator.state for r in an.rngs], "chains": chains,
                "best": best, "round": an.round, "evaluations": an.evaluations,
                "log": an.log, "elapsed_s": self.elapsed, "timeline": self.timeline}

    def restore(self, state: dict) -> None:
        if state.get("version") != CHECKPOINT_VERSION or state.get("kind") != "stack":
            raise InvalidInput("checkpoint is not a stack search checkpoint of version "
                             f"{CHECKPOINT_VERSION}")
        mine = json.loads(json.dumps(self.cfg.to_json()))
        for k, v in mine.items():
            if state["config"].get(k) != v:
                raise InvalidInput(f"checkpoint was written for {k}={state['config'].get(k)!r}, "
                                 f"this run has {k}={v!r}")
        an = self.annealer
        for r, st in zip(an.rngs, state["rng"], strict=True):
            r.bit_generator.state = st
        an.chains = [None if ch is None else {**ch, "views": self._views_from_json(ch["views"])}
                     for ch in state["chains"]]
        b = state["best"]
        an.best = None if b is None else (float(b[0]), self._views_from_json(b[1]))
        an.round = int(state["round"])
        an.evaluations = int(state["evaluations"])
        an.log = state["log"]
        self.elapsed = float(state["elapsed_s"])
        self.timeline = state.get("timeline", [])


def optimize_stack(cfg: StackConfig, executor=None, progress: bool = True,
                   checkpoint: str | os.PathLike | None = None, checkpoint_every: int = 50,
                   stop_after: int | None = None) -> StackResult:
    """Anneal K scenes jointly for the union coverage (see the module docstring).

    Parameters
    ----------
    cfg : StackConfig
    executor : brdfdiff.infra.executors.Executor, optional
        Evaluation seam (default in-process); never changes the result.
    progress : bool
        tqdm bar on stderr.
    checkpoint : path, optional
        Resumed from when it exists; rewritten atomically every ``checkpoint_every``
        evaluations and at the end.  A resumed run ends with the result of the uninterrupted
        one.
    stop_after : int, optional
        Stop (after writing the checkpoint) once this many evaluations are done (tests).
    """
    if cfg.views < 1 or cfg.evaluations < cfg.views:
        raise InvalidInput(f"need views >= 1 and evaluations >= views, got {cfg.views}, "
                         f"{cfg.evaluations}")
    if cfg.start is not None and len(cfg.start) != cfg.views:
        raise InvalidInput(f"start: {len(cfg.start)} views given for a stack of {cfg.views}")
    cfg.validate_objective()
    cfg.base.validate()
    executor = executor or SerialExecutor()
    run = _StackRun(cfg)
    an = run.annealer
    ckpt = Path(checkpoint) if checkpoint else None
    state = read_checkpoint(ckpt)
    if state is not None:
        run.restore(state)
    drive(run, executor, total=cfg.evaluations, desc=f"stack K={cfg.views}",
          postfix=lambda a: f"best union {100 * a.best[0]:.2f} %", checkpoint=ckpt,
          checkpoint_every=checkpoint_every, stop_after=stop_after, progress=progress)
    if an.best is None:
        span = "" if cfg.theta_d_span is None else (
            f" and theta_d spanning {cfg.theta_d_span[0]:g}-{cfg.theta_d_span[1]:g} deg")
        raise InvalidInput(f"no stack satisfied dark <= {cfg.max_dark:g} in every view{span}")
    score, views = an.best
    per_view = [{k: v[k] for k in ("coverage", "coverage_iso", "dark", "theta_d") if k in v}
                for v in views]
    return StackResult(cfg, [v["scene"] for v in views], score, per_view,
                       an.evaluations, an.log, run.elapsed, run.timeline,
                       [v["surface"] for v in views] if cfg.per_view_surface else [])


def stack_search_and_save(cfg: StackConfig, name: str, out=None, *, workers=None,
                          scheduler=None, progress: bool = True,
                          recipe_size=(640, 480), checkpoint=None,
                          checkpoint_every: int = 50) -> dict:
    """Run a stack search (``brdfdiff tables optimize --stack K``) and write its stack recipe,
    the stacked table and the search log.

    The recipe goes to ``stacks/NAME.json`` below the recipe directory of
    :func:`~brdfdiff.precompute.optimize.outputs.output_dirs` (so ``tables build --surface
    NAME`` finds it), or to ``out`` when given.

    Returns
    -------
    dict
        ``result`` (:class:`StackResult`), ``tables`` (at recipe size), ``union`` (their union
        coverage_4d), ``recipe_path``, ``stack_path`` and ``log_path``.
    """
    recipe_dir, table_dir, log_dir = output_dirs(out)
    with make_executor(workers, scheduler=scheduler) as ex:
        result = optimize_stack(cfg, ex, progress=progress, checkpoint=checkpoint,
                                checkpoint_every=checkpoint_every)
        recipes = result.recipes(name, *recipe_size)
        tables = ex.map(build_table, recipes)
    search = (f"brdfdiff tables optimize --family {cfg.base.surface} --stack {cfg.views} "
              f"--evaluations {result.evaluations} --seed {cfg.seed} --width {cfg.width} "
              f"--height {cfg.height}"
              + (" --per-view-surface" if cfg.per_view_surface else "")
              + ("" if cfg.theta_d_span is None else
                 " --theta-d-span {:g} {:g}".format(*cfg.theta_d_span))
              + (" --start-stack STACK" if cfg.start else "")
              + ("" if cfg.objective == "coverage" else f" --objective {cfg.objective}")
              + ("" if cfg.base.fov_deg == 50.0 else
                 f"; field of view {cfg.base.fov_deg:g} deg")
              + ("" if cfg.t0 == 0.05 else f" --t0 {cfg.t0:g}")
              + ("" if cfg.sigma0 == 0.2 else f" --sigma0 {cfg.sigma0:g}"))
    stack = StackRecipe(name, f"{cfg.views} (camera, light) views of the {cfg.base.name} "
                        f"surface, optimised jointly for union "
                        f"{'coverage_iso' if cfg.iso else 'coverage'} ({search})",
                        tuple(recipes))
    stack.validate()
    stack_dir = recipe_dir if out else recipe_dir / "stacks"
    stack_dir.mkdir(parents=True, exist_ok=True)
    rpath = write_json_atomic(stack_dir / f"{name}.json", stack.to_json(), indent=2,
                              allow_nan=True)
    key = "coverage_iso_union_search" if cfg.iso else "coverage_4d_union_search"
    extra = {"stack_name": name, "recipes": [r.to_json() for r in recipes],
             "search": {"evaluations": result.evaluations, "seed": cfg.seed,
                        "width": cfg.width, "height": cfg.height, "objective": cfg.objective,
                        key: result.coverage_union}}
    spath = write_stack(table_dir / table_file_name(name, stack.width, stack.height), tables,
                        extra)
    union = stack_coverage(tables)
    union_iso = iso_union_coverage([t.iso_histogram for t in tables])
    log = {"config": cfg.to_json(), "scenes": result.scenes, "surfaces": result.surfaces,
           "per_view": result.per_view, key: result.coverage_union,
           "coverage_4d_union_recipe_size": union,
           "coverage_iso_union_recipe_size": union_iso,
           "coverage_iso_views_recipe_size": [float(t.coverage_iso) for t in tables],
           "evaluations": result.evaluations,
           "wall_s": result.wall_s, "evals_per_s": result.evals_per_s,
           "trace_fields": ["evaluation", "chain", "round", "union_score", "feasible",
                            "accepted", "best_score"], "trace": result.log,
           "timeline_fields": ["evaluations", "elapsed_s"], "timeline": result.timeline}
    lpath = write_json_atomic(log_dir / f"{name}.log.json", log, indent=None, allow_nan=True)
    return {"result": result, "tables": tables, "union": union, "union_iso": union_iso,
            "recipe_path": rpath, "stack_path": spath, "log_path": lpath}
