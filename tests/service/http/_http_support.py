"""Shared constants and helpers of the HTTP tests (imported by name; tests are not a package)."""

from __future__ import annotations

SMALL = (160, 120)
GGX_A = {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}
GGX_B = {"model": "ggx", "params": {"alpha_x": 0.3, "alpha_y": 0.3}}


def make_client(settings, **changes):
    """A TestClient on an app built from ``settings`` with ``changes``."""
    from fastapi.testclient import TestClient

    from service.http import create_app

    return TestClient(create_app(settings.with_(**changes) if changes else settings))
