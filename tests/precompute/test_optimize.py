"""tables optimize: reproducibility, SIGKILL resume, dark constraint, ranges, workers, stacks."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import brdfdiff.precompute.optimize.evaluation as evaluation
import brdfdiff.precompute.optimize.single_view as single_view
from brdfdiff.infra.executors import ProcessExecutor, SerialExecutor
from brdfdiff.precompute.build import build_table
from brdfdiff.precompute.optimize import (
    OBJECTIVES,
    OptimizeConfig,
    evaluate,
    optimize,
    param_space,
)
from brdfdiff.precompute.optimize.evaluation import Task
from brdfdiff.precompute.optimize.single_view import best_recipe
from brdfdiff.precompute.recipes import shipped_recipes
from brdfdiff.precompute.scene import SCENE_RANGES

REPO = Path(__file__).resolve().parents[2]
TINY = dict(width=48, height=36)


def _cfg(**kw):
    base = dict(family="surface1", evaluations=16, seed=3, chains=2, **TINY)
    base.update(kw)
    return OptimizeConfig(**base)


# ------------------------------------------------------------------ ranges
@pytest.mark.parametrize("family", ["sphere", "blob", "surface1", "surface2", "surface3",
                                    "waves"])
def test_space_values_always_in_range(family):
    space = param_space(family)
    n_surface = sum(d.group == "surface" for d in space.dims)
    assert n_surface == {"sphere": 0, "blob": 0, "waves": 5}.get(family, 4)
    assert len(space.dims) - n_surface == 6
    rng = np.random.default_rng(0)
    u = np.zeros(len(space.dims))
    for i in range(600):
        if i % 100 == 0:  # restart at the corners and at random points
            u = [np.zeros(len(space.dims)), np.ones(len(space.dims)), rng.random(len(space.dims))][
                (i // 100) % 3]
        u = space.propose(rng, u, sigma=0.7)
        assert np.all((u >= 0) & (u <= 1))
        surface, scene = space.values(u)
        space.check(surface, scene)  # raises on anything out of range
        for name, (lo, hi) in SCENE_RANGES.items():
            assert lo <= scene[name] <= hi
        if "na" in surface:
            assert surface["na"] == round(surface["na"])


def test_evaluate_refuses_out_of_range_before_rendering(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("rendered an out-of-range candidate")

    monkeypatch.setattr(evaluation, "build_table", boom)
    space = param_space("surface1")
    surface, scene = space.values([0.5] * len(space.dims))
    bad = [
        ({**surface, "s": 0.2}, scene, "s"),
        ({**surface, "nr": 1.0}, scene, "nr"),
        ({**surface, "na": 7.5}, scene, "na"),
        ({**surface, "R": 13.0}, scene, "R"),
        (surface, {**scene, "rv": 0.9}, "rv"),
        (surface, {**scene, "theta_i": 95.0}, "theta_i"),
        (surface, {**scene, "ri": float("nan")}, "ri"),
    ]
    for s, sc, name in bad:
        with pytest.raises(ValueError, match=name):
            evaluate(Task("surface1", s, sc, 8, 6))


def test_run_only_evaluates_in_range(monkeypatch):
    seen = []
    real = single_view.evaluate

    def spy(task):
        param_space(task.family).check(task.surface_params, task.scene)
        seen.append(task)
        return real(task)

    monkeypatch.setattr(single_view, "evaluate", spy)
    optimize(_cfg(family="surface3", evaluations=12, sigma0=0.9), progress=False)
    assert len(seen) == 12


# ------------------------------------------------------------------ reproducibility
def test_same_seed_same_result_different_seed_differs():
    a = optimize(_cfg(), progress=False)
    b = optimize(_cfg(), progress=False)
    c = optimize(_cfg(seed=4), progress=False)
    assert a.fingerprint() == b.fingerprint()
    assert a.fingerprint() != c.fingerprint()
    assert a.evaluations == len(a.log) == 16
    assert a.best is not None


def test_result_independent_of_workers():
    cfg = _cfg(evaluations=12, chains=3)
    serial = optimize(cfg, SerialExecutor(), progress=False)
    with ProcessExecutor(2) as ex:
        parallel = optimize(cfg, ex, progress=False)
    assert serial.fingerprint() == parallel.fingerprint()


# ------------------------------------------------------------------ checkpoint / SIGKILL
_CHILD = textwrap.dedent(
    """
    import sys
    from brdfdiff.precompute.optimize import OptimizeConfig, optimize
    cfg = OptimizeConfig(family="surface2", evaluations=int(sys.argv[2]), seed=11, chains=2,
                         width=48, height=36)
    optimize(cfg, checkpoint=sys.argv[1], checkpoint_every=2, progress=False)
    """
)


def test_resume_after_sigkill_is_identical(tmp_path):
    n = 80
    ckpt = tmp_path / "run.ckpt.json"
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(ckpt), str(n)], cwd=REPO)
    try:
        deadline = time.monotonic() + 120
        done = 0
        while time.monotonic() < deadline and child.poll() is None:
            if ckpt.is_file():
                try:
                    done = json.loads(ckpt.read_text())["evaluations"]
                except (json.JSONDecodeError, KeyError):
                    done = 0
                if done >= 10:
                    break
            time.sleep(0.02)
        assert child.poll() is None, "child finished before it could be killed"
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == -signal.SIGKILL
    state = json.loads(ckpt.read_text())  # atomic writes: always a complete file
    assert 10 <= state["evaluations"] < n
    # a kill during a write may leave that write's temporary file, never a partial checkpoint
    assert len(list(tmp_path.glob(".*.tmp"))) <= 1

    cfg = OptimizeConfig(family="surface2", evaluations=n, seed=11, chains=2, width=48,
                         height=36)
    resumed = optimize(cfg, checkpoint=ckpt, checkpoint_every=2, progress=False)
    assert resumed.resumed
    assert not list(tmp_path.glob(".*.tmp"))  # the resume cleaned up
    straight = optimize(cfg, progress=False)
    assert resumed.fingerprint() == straight.fingerprint()


def test_checkpoint_for_other_config_is_refused(tmp_path):
    ckpt = tmp_path / "c.json"
    optimize(_cfg(evaluations=4), checkpoint=ckpt, checkpoint_every=2, progress=False)
    with pytest.raises(ValueError, match="seed"):
        optimize(_cfg(evaluations=4, seed=99), checkpoint=ckpt, progress=False)


def test_in_process_stop_and_resume(tmp_path):
    ckpt = tmp_path / "c.json"
    cfg = _cfg(evaluations=14, chains=3)
    optimize(cfg, checkpoint=ckpt, checkpoint_every=3, progress=False, stop_after=6)
    resumed = optimize(cfg, checkpoint=ckpt, checkpoint_every=3, progress=False)
    assert resumed.fingerprint() == optimize(cfg, progress=False).fingerprint()


# ------------------------------------------------------------------ dark constraint
def test_best_never_violates_dark_constraint_synthetic(monkeypatch):
    """Synthetic evaluator where high scores are mostly dark: best must stay feasible."""

    def fake(task):
        space = param_space(task.family)
        u = space.unit(task.surface_params, task.scene)
        score = float(u.sum())
        dark = float((u[0] + 0.3 * np.sin(40 * u[1])) % 1.0)
        return {"score": score, "coverage": score / 10, "dark": dark}

    monkeypatch.setattr(single_view, "evaluate", fake)
    res = optimize(_cfg(evaluations=400, chains=4, max_dark=0.1, start="random"),
                   progress=False)
    assert res.best is not None and res.best["dark"] <= 0.1
    feasible = [row for row in res.log if row[5] <= 0.1]
    assert res.best["score"] == max(row[3] for row in feasible)
    assert any(row[5] > 0.1 and row[3] > res.best["score"] for row in res.log)
    for row in res.log:  # the best reported at every step is a feasible evaluation
        if row[7] is not None:
            assert row[7] in {r[3] for r in feasible if r[0] <= row[0]}


def test_best_never_violates_dark_constraint_real():
    res = optimize(_cfg(family="sphere", evaluations=16, max_dark=0.02, start="random",
                        chains=4), progress=False)
    assert any(row[5] > 0.02 for row in res.log)  # the constraint actually binds
    assert res.best is not None, "no feasible evaluation: the test needs one (change seed)"
    assert res.best["dark"] <= 0.02
    r = best_recipe(res, "t", 48, 36)
    assert build_table(r).dark_fraction == pytest.approx(res.best["dark"])


def test_no_feasible_point_gives_no_recipe(monkeypatch):
    monkeypatch.setattr(single_view, "evaluate",
                        lambda t: {"score": 1.0, "coverage": 0.1, "dark": 0.5})
    res = optimize(_cfg(evaluations=6), progress=False)
    assert res.best is None
    with pytest.raises(ValueError, match="dark"):
        best_recipe(res, "x")


# ------------------------------------------------------------------ objectives
def test_objectives_prefer_uniform():
    uniform = np.ones((13, 13, 13, 13))
    peaked = np.zeros((13, 13, 13, 13))
    peaked[0, 0, 0, 0] = 5
    peaked[1, 2, 3, 4] = 1
    for name, fn in OBJECTIVES.items():
        assert fn(uniform) > fn(peaked), name
    assert OBJECTIVES["coverage"](uniform) == 1.0


@pytest.mark.parametrize("objective", ["variance", "total-variation", "hellinger"])
def test_other_objectives_run(objective):
    res = optimize(_cfg(evaluations=6, objective=objective), progress=False)
    assert res.best is not None and res.best["score"] <= 0.0


# ------------------------------------------------------------------ CLI
def test_cli_writes_recipe_table_and_log(tmp_path, capsys):
    from brdfdiff.cli import main
    from brdfdiff.precompute.recipes import load_recipe
    from brdfdiff.tables.schema import read_table

    rc = main(["tables", "optimize", "--family", "surface3", "--evaluations", "6", "--seed",
               "2", "--width", "48", "--height", "36", "--workers", "1", "--out",
               str(tmp_path), "--recipe-width", "64", "--recipe-height", "48", "--checkpoint",
               str(tmp_path / "ck.json"), "--no-progress"])
    assert rc == 0
    recipe = load_recipe(tmp_path / "surface3-opt.json")
    assert (recipe.width, recipe.height) == (64, 48)
    table = read_table(tmp_path / "surface3-opt@64x48.h5")
    assert table.width == 64
    log = json.loads((tmp_path / "surface3-opt.log.json").read_text())
    assert log["evaluations"] == 6 and len(log["trace"]) == 6
    assert log["evals_per_s"] > 0 and log["wall_s"] > 0
    assert "coverage_4d" in capsys.readouterr().out


def test_cli_bad_input_exits_2(tmp_path, capsys):
    from brdfdiff.cli import main

    assert main(["tables", "optimize", "--family", "surface1", "--max-dark", "1.5"]) == 2
    assert main(["tables", "optimize", "--family", "torus"]) == 2
    capsys.readouterr()


# ------------------------------------------------------------------ stacks
def test_stack_write_read_roundtrip(tmp_path):
    from brdfdiff.tables.schema import TableError, read_table, write_table
    from brdfdiff.tables.stackfile import read_stack, stack_coverage, write_stack

    base = shipped_recipes()["surface2"].with_size(40, 30)
    other = type(base)(**{**base.__dict__, "scene": type(base.scene)(
        **{**base.scene.__dict__, "phi_v": 10.0, "theta_i": 40.0})})
    tables = [build_table(base), build_table(other)]
    path = write_stack(tmp_path / "s.h5", tables, {"stack_name": "s"})
    views = read_stack(path)
    assert len(views) == 2
    single = write_table(tmp_path / "v0.h5", tables[0])
    ref = read_table(single)
    assert views[0].digest == ref.digest
    assert set(views[0].data) == set(ref.data)
    assert views[1].attrs["stack_view"] == 1 and views[1].width == 40
    union = stack_coverage(tables)
    assert union >= max(t.coverage_4d for t in tables)
    import h5py

    with h5py.File(path) as f:
        assert f.attrs["stack_size"] == 2
        assert f.attrs["coverage_4d_union"] == pytest.approx(union)
    with pytest.raises(TableError):
        read_stack(single)


def test_stack_optimisation_reproducible_and_feasible():
    from brdfdiff.precompute.optimize.stack import StackConfig, optimize_stack

    base = shipped_recipes()["surface2"]
    cfg = StackConfig(base=base, views=2, evaluations=14, seed=5, width=40, height=30, chains=2)
    a = optimize_stack(cfg, progress=False)
    b = optimize_stack(cfg, progress=False)
    assert a.scenes == b.scenes and a.log == b.log
    assert a.evaluations == 14 and len(a.scenes) == 2
    assert all(v["dark"] <= 0.1 for v in a.per_view)
    assert a.coverage_union >= max(v["coverage"] for v in a.per_view)


def test_rerank_picks_feasible_best_at_larger_size():
    from brdfdiff.precompute.optimize.single_view import rerank

    res = optimize(_cfg(evaluations=12, keep_top=4), progress=False)
    assert 1 <= len(res.top) <= 4
    scores = [t["score"] for t in res.top]
    assert scores == sorted(scores, reverse=True) and scores[0] == res.best["score"]
    rerank(res, 64, 48)
    assert len(res.rerank) == len(res.top)
    feasible = [r for r in res.rerank if r["dark"] <= 0.1]
    assert res.best["rerank"]["coverage"] == max(r["coverage"] for r in feasible)
    assert res.best["rerank"]["dark"] <= 0.1
    r = best_recipe(res, "t", 64, 48)
    assert build_table(r).coverage_4d == pytest.approx(res.best["rerank"]["coverage"])


def _stack_cfg(**kw):
    base = shipped_recipes()["waves"]
    args = dict(base=base, views=2, evaluations=16, seed=7, width=40, height=30, chains=2)
    args.update(kw)
    from brdfdiff.precompute.optimize.stack import StackConfig

    return StackConfig(**args)


def test_stack_search_of_the_waves_surface_is_deterministic():
    from brdfdiff.precompute.optimize.stack import optimize_stack

    a = optimize_stack(_stack_cfg(), progress=False)
    b = optimize_stack(_stack_cfg(), progress=False)
    assert a.scenes == b.scenes and a.log == b.log and a.coverage_union == b.coverage_union
    c = optimize_stack(_stack_cfg(seed=8), progress=False)
    assert c.log != a.log  # the seed is what decides
    assert [row[0] for row in a.timeline] == sorted(row[0] for row in a.timeline)


def test_stack_search_resumes_from_its_checkpoint_identically(tmp_path):
    from brdfdiff.precompute.optimize.stack import optimize_stack

    whole = optimize_stack(_stack_cfg(), progress=False)
    ckpt = tmp_path / "stack.ckpt.json"
    part = optimize_stack(_stack_cfg(), progress=False, checkpoint=ckpt, checkpoint_every=4,
                          stop_after=8)
    assert part.evaluations < whole.evaluations and ckpt.is_file()
    resumed = optimize_stack(_stack_cfg(), progress=False, checkpoint=ckpt)
    assert resumed.scenes == whole.scenes and resumed.log == whole.log
    assert resumed.coverage_union == whole.coverage_union
    with pytest.raises(ValueError, match="seed"):
        optimize_stack(_stack_cfg(seed=9), progress=False, checkpoint=ckpt)


def test_stack_with_per_view_surfaces_and_a_theta_d_span():
    """Per-view surface parameters stay in the family's ranges and reach the recipes; the
    theta_d span is a feasibility rule: the best stack meets it, and a span no view can reach
    leaves no feasible stack."""
    from brdfdiff.precompute.optimize.stack import optimize_stack

    cfg = _stack_cfg(per_view_surface=True, theta_d_span=(40.0, 41.0), evaluations=24)
    a = optimize_stack(cfg, progress=False)
    b = optimize_stack(_stack_cfg(per_view_surface=True, theta_d_span=(40.0, 41.0),
                                  evaluations=24), progress=False)
    assert a.log == b.log and a.surfaces == b.surfaces
    assert len(a.surfaces) == 2 and a.surfaces[0] != a.surfaces[1]
    space = param_space("waves")
    for sp, sc in zip(a.surfaces, a.scenes, strict=True):
        space.check(sp, sc)
    lo = min(v["theta_d"][0] for v in a.per_view)
    hi = max(v["theta_d"][1] for v in a.per_view)
    assert lo < 40 and hi >= 41
    recipes = a.recipes("t", 40, 30)
    assert [r.surface_params for r in recipes] == a.surfaces
    tables = [build_table(r) for r in recipes]
    from brdfdiff.tables.stackfile import stack_coverage

    assert stack_coverage(tables) == pytest.approx(a.coverage_union)
    with pytest.raises(ValueError, match="theta_d spanning"):
        optimize_stack(_stack_cfg(theta_d_span=(0.0, 90.0)), progress=False)


def test_theta_d_span_2_80_is_feasible_from_the_seeded_start():
    """Chain 0's seeded views (along the light; the gentlest surface between a grazing camera
    and a grazing light opposite) meet the issue's 2-80 degree theta_d span from the start."""
    from brdfdiff.precompute.optimize.stack import optimize_stack

    res = optimize_stack(_stack_cfg(per_view_surface=True, theta_d_span=(2.0, 80.0),
                                    evaluations=8, chains=2, width=64, height=48),
                         progress=False)
    lo = min(v["theta_d"][0] for v in res.per_view)
    hi = max(v["theta_d"][1] for v in res.per_view)
    assert lo < 2 and hi >= 80
    assert all(v["dark"] <= 0.1 for v in res.per_view)


def test_stack_search_can_start_from_a_given_stack():
    """``start`` puts every chain at the given views: with only the first states' budget the
    best is that stack (its union at the search size), and it never gets worse from there."""
    from brdfdiff.precompute.optimize.stack import optimize_stack

    first = optimize_stack(_stack_cfg(per_view_surface=True), progress=False)
    start = [{"scene": sc, "surface_params": sp}
             for sc, sp in zip(first.scenes, first.surfaces, strict=True)]
    again = optimize_stack(_stack_cfg(per_view_surface=True, start=start, evaluations=4),
                           progress=False)
    assert again.scenes == first.scenes and again.surfaces == first.surfaces
    assert again.coverage_union == pytest.approx(first.coverage_union)
    more = optimize_stack(_stack_cfg(per_view_surface=True, start=start, evaluations=12,
                                     t0=0.002, sigma0=0.05), progress=False)
    assert more.coverage_union >= first.coverage_union
    with pytest.raises(ValueError, match="3 views given for a stack of 2"):
        optimize_stack(_stack_cfg(start=start + start[:1]), progress=False)


# ------------------------------------------------------------------ the isotropic objective
def test_iso_objective_scores_coverage_iso():
    from brdfdiff.precompute.coverage import N_ISO_CELLS
    from brdfdiff.tables.direction_table import Recipe

    base = shipped_recipes()["waves"].with_size(48, 36)
    task = Task("waves", dict(base.surface_params), base.scene.to_json(), 48, 36, "iso", 128,
                70.0, tangent_field="radial")
    got = evaluate(task)
    table = build_table(Recipe("t", "waves", dict(base.surface_params), base.scene, 48, 36,
                               tangent_field="radial", fov_deg=70.0), grid=128)
    assert got["score"] == got["coverage_iso"] == table.coverage_iso
    assert got["score"] == np.count_nonzero(table.iso_histogram) / N_ISO_CELLS
    assert evaluate(Task(**{**task.__dict__, "objective": "4d"}))["score"] == table.coverage_4d


def test_iso_search_keeps_its_objective_and_fov():
    res = optimize(_cfg(evaluations=8, objective="iso", fov_deg=80.0), progress=False)
    assert res.best["score"] == res.best["coverage_iso"] > 0
    recipe = best_recipe(res, "iso-test", 64, 48)
    assert recipe.fov_deg == 80.0
    assert "--objective iso" in recipe.description and "--fov 80" in recipe.description
    with pytest.raises(ValueError, match="fov_deg"):
        optimize(_cfg(fov_deg=150.0), progress=False)


def test_stack_search_on_the_isotropic_domain():
    from brdfdiff.precompute.optimize.stack import StackConfig, optimize_stack
    from brdfdiff.tables.stackfile import iso_union_coverage

    base = shipped_recipes()["waves"]
    cfg = StackConfig(base=base, views=2, evaluations=10, seed=4, width=40, height=30,
                      chains=2, objective="iso")
    a = optimize_stack(cfg, progress=False)
    assert a.scenes == optimize_stack(cfg, progress=False).scenes
    assert cfg.to_json()["objective"] == "iso"
    assert "objective" not in StackConfig(base=base, views=2, evaluations=10).to_json()
    views = [build_table(r) for r in a.recipes("s", 40, 30)]
    assert a.coverage_union == pytest.approx(iso_union_coverage([v.iso_histogram
                                                                 for v in views]))
    assert a.coverage_union >= max(v["coverage_iso"] for v in a.per_view)
    with pytest.raises(ValueError, match="objective"):
        optimize_stack(StackConfig(base=base, views=2, evaluations=4, width=40, height=30,
                                   objective="hellinger"), progress=False)


def test_cli_iso_objective(tmp_path, capsys):
    from brdfdiff.cli import main
    from brdfdiff.precompute.recipes import load_recipe

    rc = main(["tables", "optimize", "--family", "waves", "--objective", "iso", "--fov", "70",
               "--evaluations", "6", "--width", "48", "--height", "36", "--workers", "1",
               "--out", str(tmp_path), "--recipe-width", "64", "--recipe-height", "48",
               "--no-progress"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "coverage_iso" in out
    assert load_recipe(tmp_path / "waves-opt.json").fov_deg == 70.0
    log = json.loads((tmp_path / "waves-opt.log.json").read_text())
    assert 0 < log["recipe_size_coverage_iso"] <= 1 and log["config"]["objective"] == "iso"
    rc = main(["tables", "optimize", "--family", "waves", "--stack", "2", "--objective", "iso",
               "--evaluations", "4", "--width", "40", "--height", "30", "--workers", "1",
               "--out", str(tmp_path), "--recipe-width", "48", "--recipe-height", "36",
               "--no-progress", "--chains", "1"])
    assert rc == 0
    assert "union coverage_iso" in capsys.readouterr().out
    log = json.loads((tmp_path / "waves-stack2.log.json").read_text())
    assert "coverage_iso_union_search" in log and len(log["coverage_iso_views_recipe_size"]) == 2
