"""One validated request (brdfdiff.request.CompareRequest): each bad value gets the same
message from the Python API, the command line, the HTTP service and the gate."""

from __future__ import annotations

import json

import pytest
from _http_support import GGX_A, GGX_B, SMALL
from _http_support import error_detail as _detail

import brdfdiff
from brdfdiff.cli import main
from brdfdiff.errors import BrdfdiffError
from brdfdiff.request import CompareRequest

# (request field, bad value, command-line arguments, HTTP status)
CASES = [
    ("metrics", ["rmse", "bogus"], ["--metrics", "rmse,bogus"], 422),
    ("region", "moon", ["--region", "moon"], 422),
    ("implementation", "slow", ["--implementation", "slow"], 422),
    ("blind_spot_domain", "5d", ["--blind-spot-domain", "5d"], 422),
    ("surfaces", ["teapot"], ["--surface", "teapot"], 404),
]


def _message(field, value):
    with pytest.raises(BrdfdiffError) as info:
        CompareRequest.build(**{field: value}, known_surfaces=["surface2", "sphere"])
    return str(info.value).split("; available:")[0]


@pytest.mark.parametrize("field, value, argv, status", CASES, ids=[c[0] for c in CASES])
def test_the_same_message_on_every_front_end(field, value, argv, status, client, http_tables,
                                             monkeypatch, capsys):
    expected = _message(field, value)
    assert expected.startswith(f"{field}: ")
    # Python API
    with pytest.raises(BrdfdiffError) as info:
        brdfdiff.compare(GGX_A, GGX_B, resolution=SMALL, tables=http_tables, **{field: value})
    assert str(info.value).startswith(expected)
    # command line: exit 2 and the message as its one line
    monkeypatch.setenv("BRDFDIFF_TABLES", str(http_tables))
    rc = main(["compare", json.dumps(GGX_A), json.dumps(GGX_B), "--resolution", "160x120",
               *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith(f"brdfdiff: error: {expected}")
    # HTTP: the detail of a 422 (404 for an unknown surface)
    r = client.post("/v1/compare", json={"reference": GGX_A, "test": GGX_B, field: value})
    assert _detail(r, status).startswith(expected)
    # the gate: the pair's error, after the pair's name
    # the gate: refused before the run (after the option's name) or the pair's error
    try:
        report = brdfdiff.check(GGX_A, GGX_B, resolution=SMALL, **{field: value})
        message = " ".join(p.error for p in report.outcomes if p.error)
    except BrdfdiffError as exc:
        message = str(exc)
    assert expected in message
