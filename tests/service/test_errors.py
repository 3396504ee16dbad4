"""One error taxonomy (brdfdiff.errors): bad input is the caller's, everything else is a bug,
and each front end says which.  Faults are injected deep in the engine (the shading step of a
compare), where nothing but a bug can raise them."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

import brdfdiff
import brdfdiff.engine as engine
from brdfdiff.cli import EXIT_BAD_INPUT, EXIT_INTERNAL, main
from brdfdiff.errors import BrdfdiffError, InvalidInput, NotFound
from brdfdiff.table_store import TableStore

A = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
B = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}
FAULTS = [KeyError("coverage_4d"), ZeroDivisionError("division by zero")]


def _inject(monkeypatch, fault):
    def shade(*_args, **_kwargs):
        raise fault

    monkeypatch.setattr(engine, "shade", shade)


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    d = tmp_path_factory.mktemp("tables")
    TableStore(d).get("sphere", (48, 36))
    return d


@pytest.mark.parametrize("fault", FAULTS, ids=lambda f: type(f).__name__)
def test_python_api_raises_the_original_exception(monkeypatch, tables, fault):
    _inject(monkeypatch, fault)
    with pytest.raises(type(fault)) as info:
        brdfdiff.compare(A, B, surfaces=["sphere"], resolution=(48, 36), tables=tables)
    assert type(info.value) is type(fault) and not isinstance(info.value, BrdfdiffError)
    assert "surfaces" not in str(info.value)  # not relabelled as an unknown surface


@pytest.mark.parametrize("fault", FAULTS, ids=lambda f: type(f).__name__)
def test_cli_exits_3_with_the_traceback(monkeypatch, tables, capsys, fault):
    _inject(monkeypatch, fault)
    monkeypatch.setenv("BRDFDIFF_TABLES", str(tables))
    rc = main(["compare", json.dumps(A), json.dumps(B), "--surface", "sphere",
               "--resolution", "48x36"])
    err = capsys.readouterr().err
    assert rc == EXIT_INTERNAL == 3
    assert "Traceback (most recent call last)" in err and type(fault).__name__ in err
    assert "internal error" in err.splitlines()[-1]


@pytest.mark.parametrize("fault", FAULTS, ids=lambda f: type(f).__name__)
def test_the_gate_reports_a_crash_not_bad_input(monkeypatch, tables, capsys, fault):
    _inject(monkeypatch, fault)
    with pytest.raises(type(fault)):
        brdfdiff.check(A, B, surfaces=["sphere"], resolution=(48, 36))
    monkeypatch.setenv("BRDFDIFF_TABLES", str(tables))
    rc = main(["check", json.dumps(A), json.dumps(B), "--surface", "sphere",
               "--resolution", "48x36"])
    assert rc == EXIT_INTERNAL
    assert "Traceback" in capsys.readouterr().err


def test_bad_input_is_still_bad_input(tables, capsys, monkeypatch):
    """The same front ends on real bad input: the taxonomy's classes, exit 2, one line."""
    with pytest.raises(NotFound, match="surfaces: unknown surface 'teapot'") as info:
        brdfdiff.compare(A, B, surfaces=["teapot"], tables=tables)
    assert info.value.kind == "surface"
    with pytest.raises(InvalidInput, match="blind_spot_domain"):
        brdfdiff.compare(A, B, surfaces=["sphere"], resolution=(48, 36), tables=tables,
                         blind_spot_domain="5d")
    monkeypatch.setenv("BRDFDIFF_TABLES", str(tables))
    rc = main(["compare", json.dumps(A), json.dumps(B), "--surface", "teapot"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == EXIT_BAD_INPUT and len(err) == 1 and "teapot" in err[0]


# the boundaries that map exceptions to client errors: none may catch ValueError or
# LookupError wholesale (a KeyError is a LookupError; a numpy or h5py ValueError is a bug)
BOUNDARIES = ["service/http/deps.py", "service/http/routers/compare.py",
              "service/http/routers/brdfs.py", "service/http/routers/render.py",
              "service/http/bodies.py", "service/cli/__init__.py", "service/api.py",
              "service/gate/runner.py"]
WHOLESALE = re.compile(r"except\s*\(?[^:\n]*\b(ValueError|LookupError|KeyError)\b")


@pytest.mark.parametrize("path", BOUNDARIES)
def test_no_boundary_catches_value_or_lookup_errors_wholesale(path):
    repo = Path(__file__).resolve().parents[2]
    hits = []
    for n, line in enumerate((repo / path).read_text().splitlines(), 1):
        if WHOLESALE.search(line) and "wholesale-ok" not in line:
            hits.append(f"{path}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)
