"""HTTP front end of the error taxonomy: a fault deep in the engine is a 500 with a request id
(the traceback logged under that id), never a 404 or 422; bad input stays a 4xx."""

from __future__ import annotations

import logging

import pytest
from _http_support import GGX_A, GGX_B
from _http_support import compare_request as _compare

import brdfdiff.engine as engine


@pytest.mark.parametrize("fault", [KeyError("coverage_4d"), ZeroDivisionError("division by zero")],
                         ids=lambda f: type(f).__name__)
def test_engine_fault_is_a_500_with_a_request_id(http_settings, monkeypatch, caplog, fault):
    def shade(*_args, **_kwargs):
        raise fault

    monkeypatch.setattr(engine, "shade", shade)
    caplog.set_level(logging.ERROR, logger="brdfdiff.http")
    from fastapi.testclient import TestClient

    from brdfdiff.http import create_app

    # the server's answer, as a client sees it (the test client would re-raise the exception)
    with TestClient(create_app(http_settings), raise_server_exceptions=False) as c:
        r = c.post("/v1/compare", json={"reference": GGX_A, "test": GGX_B})
        assert r.status_code == 500, r.text
        body = r.json()
        rid = body["request_id"]
        assert len(rid) == 16 and rid in body["detail"] and r.headers["X-Request-Id"] == rid
        assert type(fault).__name__ not in r.text  # no traceback reaches the client
        logged = [rec for rec in caplog.records if rid in rec.getMessage()]
        assert logged and logged[0].exc_info[0] is type(fault)
        # the service still answers, and bad input is still bad input
        assert c.get("/v1/health").status_code == 200
        bad = _compare(c, surfaces=["teapot"])
        assert bad.status_code == 404 and "teapot" in bad.json()["detail"]
