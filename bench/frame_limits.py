"""What limits the coverage of one image: the same pixels with parts of their frames replaced.

    python bench/frame_limits.py                       # surface2-opt and waves at 320x240
    python bench/frame_limits.py waves --size 640x480

For each recipe the table is rendered once (with the radial tangent field); over its lit pixels
the world directions to the light and to the camera are kept and the local frame is replaced:

* ``rendered``: the frames as rendered (the recipe's coverage_4d with the radial field);
* ``random frames``: uniformly random rotations (scipy), kept where both directions stay above
  the tangent plane, one per pixel (the bound "over all local frames");
* ``random turn``: each pixel's own normal, its tangent turned about it by a uniform angle;
* ``shuffled radial``: each pixel's own normal, its tangent built from the radial direction of
  another (randomly chosen) lit pixel;
* ``swirl``: each pixel's own normal with the swirl field's tangent
  (:data:`brdfdiff.precompute.frames.SWIRL_TURN`, ``SWIRL_FREQ``).

Printed: coverage_4d (%) of each variant; seeded, so the figures repeat.
"""

from __future__ import annotations

import argparse

import numpy as np

from brdfdiff.precompute.build import build_table
from brdfdiff.precompute.coverage import N_NODES
from brdfdiff.precompute.frames import SWIRL_FREQ, SWIRL_TURN
from brdfdiff.precompute.recipes import shipped_recipes
from brdfdiff.tables.direction_table import Recipe


def _bins(v: np.ndarray) -> np.ndarray:
    """Flat (beta, alpha) onion bin of local unit vectors (coverage module's rule)."""
    beta = np.degrees(np.arcsin(np.clip(v[:, 0], -1, 1)))
    alpha = np.degrees(np.arctan2(v[:, 1], v[:, 2]))
    kb = np.clip(np.rint((beta + 90) / 15), 0, N_NODES - 1).astype(np.int64)
    ka = np.clip(np.rint((alpha + 90) / 15), 0, N_NODES - 1).astype(np.int64)
    return kb * N_NODES + ka


def _coverage(wi, wv, n, t) -> float:
    b = np.cross(n, t)

    def local(w):
        return np.stack([(w * t).sum(1), (w * b).sum(1), (w * n).sum(1)], 1)

    return np.unique(_bins(local(wi)) * N_NODES**2 + _bins(local(wv))).size / N_NODES**4


def _tangent_from(azimuth: np.ndarray, n: np.ndarray) -> np.ndarray:
    a = np.stack([np.cos(azimuth), np.sin(azimuth), np.zeros_like(azimuth)], 1)
    t = a - (a * n).sum(1, keepdims=True) * n
    return t / np.linalg.norm(t, axis=1, keepdims=True)


def limits(recipe, seed: int = 0) -> dict:
    table = build_table(recipe)
    img = table.image
    lit = img.mask == 1
    pos = img.position[lit].astype(np.float64)
    n = img.normal[lit].astype(np.float64)
    t = img.tangent[lit].astype(np.float64)
    scene = recipe.scene
    wi = np.asarray(scene.light().position) - pos
    wv = np.asarray(scene.camera(recipe.fov_deg).position) - pos
    wi /= np.linalg.norm(wi, axis=1, keepdims=True)
    wv /= np.linalg.norm(wv, axis=1, keepdims=True)
    rng = np.random.default_rng(seed)
    out = {"rendered": _coverage(wi, wv, n, t)}

    from scipy.spatial.transform import Rotation

    rot = Rotation.random(6 * len(n), random_state=seed).as_matrix()
    a = np.einsum("nij,nj->ni", rot, np.repeat(wi, 6, 0))
    c = np.einsum("nij,nj->ni", rot, np.repeat(wv, 6, 0))
    ok = (a[:, 2] > 0) & (c[:, 2] > 0)
    a, c = a[ok][: len(n)], c[ok][: len(n)]
    out["random frames"] = np.unique(_bins(a) * N_NODES**2 + _bins(c)).size / N_NODES**4

    turn = rng.uniform(0, 2 * np.pi, len(n))
    b = np.cross(n, t)
    out["random turn"] = _coverage(wi, wv, n, np.cos(turn)[:, None] * t
                                   + np.sin(turn)[:, None] * b)
    other = rng.permutation(len(n))
    out["shuffled radial"] = _coverage(wi, wv, n, _tangent_from(
        np.arctan2(pos[other, 1], pos[other, 0]), n))
    swirl = np.arctan2(pos[:, 1], pos[:, 0]) + SWIRL_TURN * np.sin(
        2 * np.pi * SWIRL_FREQ * pos[:, 0]) * np.sin(2 * np.pi * SWIRL_FREQ * pos[:, 1])
    out["swirl"] = _coverage(wi, wv, n, _tangent_from(swirl, n))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*", default=["surface2-opt", "waves"])
    ap.add_argument("--size", default="320x240", metavar="WxH")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.lower().split("x"))
    recipes = shipped_recipes()
    print(f"coverage_4d (%) at {w}x{h}, lit pixels of the radial-field render")
    cols = ["rendered", "random frames", "random turn", "shuffled radial", "swirl"]
    print("| recipe | " + " | ".join(cols) + " |")
    print("|---" * (len(cols) + 1) + "|")
    for name in args.names:
        r = recipes[name]
        r = Recipe(r.name, r.surface, r.surface_params, r.scene, w, h, "radial", r.fov_deg)
        res = limits(r)
        print(f"| {name} | " + " | ".join(f"{100 * res[c]:.2f}" for c in cols) + " |",
              flush=True)


if __name__ == "__main__":
    main()
