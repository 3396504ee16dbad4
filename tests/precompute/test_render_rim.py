"""Normals at the rim of HS (r = k, where its slope has no bound) are the surface's own.

Each stored normal is checked against the analytic normal at an independently found hit: the
pixel's exact ray (the camera's image plane), the first sign change of
g(t) = z_ray(t) - f(x(t), y(t)) sampled every 0.5 µm in a 20 µm window around the stored hit,
then bisected to 1e-13 m, with f and its gradient from the vectorised surface evaluator.  A
ray that meets the rim hits the surface there; only surface3's m2 step (a real jump of f) has
vertical wall normals, and it is not checked here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfdiff.precompute.recipes import shipped_recipes
from brdfdiff.precompute.render import render_directions
from brdfdiff.precompute.scene import Camera
from brdfdiff.precompute.surfaces import (
    HS_RADIUS,
    evaluate_surface,
    resolve_surface_params,
    surface_spec,
)

LIMIT_DEG = 0.01


def _pixel_rays(camera: Camera, width: int, height: int):
    u, v, right, up, forward = camera.image_plane(width, height)
    d = forward[None, None, :] + u[None, :, None] * right + v[:, None, None] * up
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def _exact_normals(surface, params, origin, dirs, t_guess):
    """Analytic unit normals (N, 3) at the first root of g near ``t_guess`` (N,); NaN rows
    where no sign change lies in the window."""
    def g(t):
        x = origin[0] + t * dirs[:, 0]
        y = origin[1] + t * dirs[:, 1]
        f, _, _ = evaluate_surface(surface, params, x, y)
        return origin[2] + t * dirs[:, 2] - f

    offsets = np.linspace(-1e-5, 1e-5, 41)
    ts = t_guess[:, None] + offsets[None, :]
    gs = np.stack([g(ts[:, k]) for k in range(ts.shape[1])], axis=1)
    change = (gs[:, :-1] > 0) & (gs[:, 1:] <= 0)
    found = change.any(axis=1)
    first = np.argmax(change, axis=1)
    rows = np.arange(len(t_guess))
    a = ts[rows, first]
    b = ts[rows, first + 1]
    for _ in range(60):  # 0.5 µm / 2^60: far below 1e-13 m
        mid = 0.5 * (a + b)
        above = g(mid) > 0
        a = np.where(above, mid, a)
        b = np.where(above, b, mid)
    t = 0.5 * (a + b)
    x = origin[0] + t * dirs[:, 0]
    y = origin[1] + t * dirs[:, 1]
    _, fx, fy = evaluate_surface(surface, params, x, y)
    n = np.stack([-fx, -fy, np.ones_like(fx)], axis=1)
    steep = ~np.isfinite(n).all(axis=1) | (np.abs(n[:, :2]).max(axis=1) > 1e150)
    m = np.maximum(np.abs(fx), np.abs(fy))[steep]
    n[steep] = np.stack([-fx[steep] / m, -fy[steep] / m, np.zeros_like(m)], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n[~found] = np.nan
    return n


def _worst_angle_deg(recipe, camera: Camera, width: int, height: int):
    """(hits, worst angle in degrees, wall normals) of a render of ``recipe``'s surface."""
    spec = surface_spec(recipe.surface)
    _, packed = resolve_surface_params(recipe.surface, recipe.surface_params)
    img = render_directions(spec.kind, packed, camera, recipe.scene.light(), width, height,
                            recipe.tangent_field)
    hit = img.mask >= 1  # lit, shadowed or facing away: every pixel that stores a normal
    dirs = _pixel_rays(camera, width, height)[hit]
    cam = np.asarray(camera.position, float)
    stored = img.normal[hit].astype(np.float64)
    t_guess = np.linalg.norm(img.position[hit].astype(np.float64) - cam, axis=1)
    exact = _exact_normals(recipe.surface, recipe.surface_params, cam, dirs, t_guess)
    stored /= np.linalg.norm(stored, axis=1, keepdims=True)  # float32: |n| = 1 +- 1e-7
    # atan2(|a x b|, a . b): accurate for small angles, where arccos(a . b) is not
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(stored, exact), axis=1),
                                  np.sum(stored * exact, axis=1)))
    angle[~np.isfinite(angle)] = 180.0  # no root where the renderer put one
    walls = int(np.count_nonzero(stored[:, 2] == 0.0))
    return int(hit.sum()), float(angle.max()), walls


@pytest.mark.parametrize("name", ["surface2", "waves"])
def test_every_normal_of_the_640x480_table_is_the_surfaces(name):
    recipe = shipped_recipes()[name]
    hits, worst, walls = _worst_angle_deg(recipe, recipe.scene.camera(recipe.fov_deg), 640,
                                          480)
    assert hits > 200_000
    assert walls == 0
    assert worst <= LIMIT_DEG, worst


@pytest.mark.parametrize("name", ["surface2", "waves"])
def test_rim_sampled_densely(name):
    # 16 cameras at the recipe's camera position, 0.5 degree field of view, each aimed at a
    # point of the rim r = k: 64 x 64 rays across the rim per camera
    recipe = shipped_recipes()[name]
    base = recipe.scene.camera(recipe.fov_deg)
    total = 0
    for phi in np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False):
        x, y = HS_RADIUS * math.cos(phi), HS_RADIUS * math.sin(phi)
        z = float(evaluate_surface(recipe.surface, recipe.surface_params, x, y)[0])
        cam = Camera(base.position, look_at=(x, y, z), fov_deg=0.5)
        hits, worst, walls = _worst_angle_deg(recipe, cam, 64, 64)
        assert walls == 0, phi
        assert worst <= LIMIT_DEG, (phi, worst)
        total += hits
    assert total > 50_000
