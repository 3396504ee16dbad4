import numpy as np
import pytest

from brdfdiff.precompute.build import build_table
from brdfdiff.precompute.frames import local_angles
from brdfdiff.precompute.render import render_directions
from brdfdiff.precompute.scene import Scene
from brdfdiff.precompute.surfaces import evaluate_surface, resolve_surface_params, surface_spec
from brdfdiff.precompute.tracing import trace_rays
from brdfdiff.tables.direction_table import Recipe

NAMES = ("sphere", "blob", "surface1", "surface2", "surface3", "waves")


@pytest.mark.parametrize("name", NAMES)
def test_hit_points_lie_on_the_surface(small_tables, name):
    t = small_tables[name]
    img = t.image
    hit = img.mask > 0
    assert hit.mean() > 0.3
    p = img.position[hit].astype(np.float64)
    z, _, _ = evaluate_surface(name, t.surface_params, p[:, 0], p[:, 1])
    err = np.abs(p[:, 2] - z)
    wall = np.abs(img.normal[hit][:, 2]) < 1e-6
    if name == "surface3":
        # The literal m2 cuts the folds at r = s: a 1 mm step whose vertical wall some rays hit.
        r = np.hypot(p[wall, 0], p[wall, 1])
        assert np.all(np.abs(r - t.surface_params["s"]) < 1e-6)
        assert wall.mean() < 0.01
    else:
        assert not wall.any()
    # float32 storage of (x, y) moves f by up to |grad f| * 4e-8 m: exclude near-vertical spots
    # (hemisphere rims), which the float64 test below covers.
    _, zx, zy = evaluate_surface(name, t.surface_params, p[:, 0], p[:, 1])
    moderate = np.hypot(zx, zy) < 20
    if name == "surface3":  # float32 (x, y) may land on the other side of the m2 step
        moderate &= np.abs(np.hypot(p[:, 0], p[:, 1]) - t.surface_params["s"]) > 1e-6
    assert np.nanmax(err[~wall & moderate]) <= 1e-6


@pytest.mark.parametrize("name", NAMES)
def test_float64_hits_lie_on_the_surface(small_tables, name):
    t = small_tables[name]
    spec = surface_spec(name)
    _, packed = resolve_surface_params(name, t.surface_params)
    cam = np.array(t.camera["position"])
    dirs = t.recipe.scene.camera().ray_directions(t.width, t.height)[::3, ::3].reshape(-1, 3)
    th = trace_rays(spec.kind, packed, np.tile(cam, (len(dirs), 1)), dirs)
    hit = th > 0
    q = cam + th[hit, None] * dirs[hit]
    z, _, _ = evaluate_surface(name, t.surface_params, q[:, 0], q[:, 1])
    err = np.abs(q[:, 2] - z)
    step = err > 1e-4  # surface3's m2 step wall
    assert step.mean() < 0.01
    assert err[~step].max() <= 1e-6


@pytest.mark.parametrize("name", NAMES)
def test_hit_points_lie_on_their_camera_rays(small_tables, name):
    t = small_tables[name]
    cam = np.array(t.camera["position"])
    recipe = t.recipe
    dirs = recipe.scene.camera(recipe.fov_deg).ray_directions(t.width, t.height)
    hit = t.image.mask > 0
    p = t.image.position[hit].astype(np.float64)
    d = dirs[hit]
    v = p - cam
    off_ray = np.linalg.norm(v - np.sum(v * d, -1)[:, None] * d, axis=-1)
    assert off_ray.max() < 2e-6  # float32 storage of positions


@pytest.mark.parametrize("name", ("surface1", "surface2", "surface3", "waves"))
def test_first_intersection_no_earlier_crossing(small_tables, name):
    """Dense sampling (0.2 mm) of g(t) in front of each hit finds no earlier crossing."""
    t = small_tables[name]
    _, packed = resolve_surface_params(name, t.surface_params)
    cam = np.array(t.camera["position"])
    dirs = t.recipe.scene.camera().ray_directions(t.width, t.height)
    rng = np.random.default_rng(1)
    rows, cols = np.nonzero(t.image.mask > 0)
    pick = rng.choice(rows.size, 150, replace=False)
    for k in pick:
        d = dirs[rows[k], cols[k]]
        p = t.image.position[rows[k], cols[k]].astype(np.float64)
        t_hit = np.linalg.norm(p - cam)
        ts = np.arange(0.0, t_hit - 1e-4, 2e-4)
        q = cam + ts[:, None] * d
        z, _, _ = evaluate_surface(name, t.surface_params, q[:, 0], q[:, 1])
        inside = np.isfinite(z)
        assert np.all(q[inside, 2] - z[inside] > -1e-9), (name, rows[k], cols[k])


def test_sphere_hits_match_closed_form():
    rho = 0.2
    _, packed = resolve_surface_params("sphere", {"rho": rho})
    rng = np.random.default_rng(3)
    o = np.array([0.3, -0.2, 0.5])
    targets = np.column_stack([rng.uniform(-0.15, 0.15, 300), rng.uniform(-0.15, 0.15, 300),
                               np.zeros(300)])
    d = targets - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t = trace_rays(surface_spec("sphere").kind, packed, np.tile(o, (300, 1)), d)
    # |o + t d|^2 = rho^2, nearest root
    b = d @ o
    c = o @ o - rho**2
    disc = b * b - c
    expect = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), -1.0)
    hit = (expect > 0) & ((o + expect[:, None] * d)[:, 2] > 0)
    assert hit.sum() > 200
    assert np.max(np.abs(t[hit] - expect[hit])) < 1e-8


def test_thin_spike_is_not_skipped():
    """A ray grazing over surface2's narrow crests hits the first crest, not a later one."""
    name = "surface2"
    spec = surface_spec(name)
    _, packed = resolve_surface_params(name, {"nr": 15.0, "s": 0.12})
    rng = np.random.default_rng(5)
    n = 400
    o = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), np.full(n, 0.25)])
    d = np.column_stack([rng.normal(size=n), rng.normal(size=n), np.full(n, -0.35)])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t = trace_rays(spec.kind, packed, o, d)
    for k in np.nonzero(t > 0)[0]:
        ts = np.arange(0.0, t[k] - 2e-5, 5e-5)
        q = o[k] + ts[:, None] * d[k]
        z, _, _ = evaluate_surface(name, {"nr": 15.0, "s": 0.12}, q[:, 0], q[:, 1])
        inside = np.isfinite(z)
        assert np.all(q[inside, 2] > z[inside])


@pytest.mark.parametrize("name", NAMES)
def test_frames_are_orthonormal_and_normal_matches_gradient(small_tables, name):
    t = small_tables[name]
    hit = t.image.mask > 0
    n = t.image.normal[hit].astype(np.float64)
    tg = t.image.tangent[hit].astype(np.float64)
    assert np.allclose(np.linalg.norm(n, axis=1), 1, atol=1e-6)
    assert np.allclose(np.linalg.norm(tg, axis=1), 1, atol=1e-6)
    assert np.max(np.abs(np.sum(n * tg, 1))) < 1e-6
    p = t.image.position[hit].astype(np.float64)
    _, zx, zy = evaluate_surface(name, t.surface_params, p[:, 0], p[:, 1])
    ref = np.column_stack([-zx, -zy, np.ones_like(zx)])
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    smooth = np.abs(n[:, 2]) > 1e-6  # surface3's step walls have horizontal normals
    if name == "surface3":  # float32 (x, y) may land on the other side of the m2 step
        smooth &= np.abs(np.hypot(p[:, 0], p[:, 1]) - t.surface_params["s"]) > 1e-5
    assert np.max(np.abs(ref[smooth] - n[smooth])) < 1e-4


@pytest.mark.parametrize("name", NAMES)
def test_stored_angles_equal_recomputed(small_tables, name):
    t = small_tables[name]
    img = t.image
    hit = img.mask > 0
    th_i, ph_i, th_v, ph_v, dist = local_angles(
        img.position.astype(np.float64), img.normal.astype(np.float64),
        img.tangent.astype(np.float64), t.camera["position"], t.light["position"],
    )
    for stored, recomputed in ((img.theta_i, th_i), (img.theta_v, th_v)):
        assert np.max(np.abs(stored[hit] - recomputed[hit])) < 1e-4
    for stored, recomputed in ((img.phi_i, ph_i), (img.phi_v, ph_v)):
        diff = np.abs(stored[hit] - recomputed[hit])
        diff = np.minimum(diff, 2 * np.pi - diff)
        sin_t = np.sin(th_i[hit] if stored is img.phi_i else th_v[hit])
        assert np.max(diff * sin_t) < 1e-4
    assert np.max(np.abs(img.light_distance[hit] - dist[hit])) < 1e-5
    assert np.all(np.isnan(img.theta_i[~hit]))
    assert np.all((img.phi_i[hit] >= 0) & (img.phi_i[hit] < 2 * np.pi))


def test_mask_semantics(small_tables):
    for t in small_tables.values():
        img = t.image
        hit = img.mask > 0
        lit = img.mask == 1
        away = img.mask == 3
        assert np.all(img.theta_i[lit] < np.pi / 2)
        assert np.all(img.theta_i[away] >= np.pi / 2 - 1e-6)
        assert np.all(img.theta_v[hit] <= np.pi / 2 + 1e-3)


def test_light_behind_everything_gives_no_lit_pixels():
    """A light below the plane (outside the recipe ranges, so through the renderer itself)
    lights nothing: every surface pixel faces away from it."""
    from brdfdiff.precompute.scene import Camera, PointLight, spherical_to_cartesian

    spec = surface_spec("surface1")
    _, packed = resolve_surface_params("surface1", {})
    cam = Camera(tuple(float(v) for v in spherical_to_cartesian(0.6, 30, 0)))
    below = PointLight(tuple(float(v) for v in spherical_to_cartesian(5, 179, 0)))
    img = render_directions(spec.kind, packed, cam, below, 80, 60, "radial", 256)
    assert (img.mask > 0).all()  # the camera sees the surface everywhere
    assert not (img.mask == 1).any()
    assert (img.mask == 3).all()


def test_light_straight_above_lights_almost_everything():
    r = Recipe("x", "surface1", {}, Scene(0.6, 30, 0, 5, 0, 0), 80, 60)
    t = build_table(r)
    # A light straight above can only be hidden by the surface itself: dark pixels are rare.
    assert (t.image.mask == 1).mean() > 0.8
    assert t.dark_fraction < 0.2


def test_same_build_twice_is_identical(recipes):
    r = recipes["surface2"].with_size(120, 90)
    a = build_table(r).image
    b = build_table(r).image
    for key in ("theta_i", "phi_i", "theta_v", "phi_v", "mask", "position"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


def test_surface1_pole_first_hit():
    """surface1 takes every value in [-s, s] at its pole (f depends on phi at r = 0), so no
    gradient bound holds there: rays aimed within 2 mm of the pole still return the first
    crossing (1 um sampling near the pole, 0.2 mm elsewhere, finds none earlier)."""
    name = "surface1"
    params = {"s": 0.12, "na": 9.0}
    spec = surface_spec(name)
    _, packed = resolve_surface_params(name, params)
    rng = np.random.default_rng(11)
    n = 300
    target = np.column_stack([rng.uniform(-2e-3, 2e-3, n), rng.uniform(-2e-3, 2e-3, n),
                              rng.uniform(-0.1, 0.1, n)])
    o = np.column_stack([rng.uniform(-0.4, 0.4, n), rng.uniform(-0.4, 0.4, n), np.full(n, 0.5)])
    d = target - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t = trace_rays(spec.kind, packed, o, d)
    assert (t > 0).mean() > 0.9
    # a vertical ray exactly through the pole meets f(0) = cap(0) = 0 at z = 0
    down = trace_rays(spec.kind, packed, np.array([[0.0, 0.0, 0.5]]), np.array([[0.0, 0.0, -1]]))
    assert abs(down[0] - 0.5) < 1e-9
    for k in range(n):
        dxy = d[k, :2]
        t_close = -(o[k, :2] @ dxy) / (dxy @ dxy)  # closest approach to the pole
        span = 5e-3 / np.linalg.norm(dxy)
        stop = t[k] - 1e-7 if t[k] > 0 else t_close + span
        ts = np.concatenate([np.arange(0.0, stop, 2e-4),
                             np.arange(max(0.0, t_close - span), min(stop, t_close + span), 1e-6)])
        q = o[k] + ts[:, None] * d[k]
        z, _, _ = evaluate_surface(name, params, q[:, 0], q[:, 1])
        inside = np.isfinite(z)
        assert np.all(q[inside, 2] - z[inside] > -1e-9), k


@pytest.mark.parametrize("field", ["radial", "azimuthal", "fixed", "swirl"])
def test_tangent_follows_its_field(recipes, field):
    """Every tangent is the field's reference direction projected on the tangent plane:
    e_r, e_phi, world +x, or e_r turned by pi sin(2 pi 20 x) sin(2 pi 20 y) (swirl)."""
    r = recipes["waves"]
    t = build_table(Recipe("t", r.surface, r.surface_params, r.scene, 80, 60, field))
    hit = t.image.mask > 0
    p = t.image.position[hit].astype(np.float64)
    n = t.image.normal[hit].astype(np.float64)
    tg = t.image.tangent[hit].astype(np.float64)
    phi = np.arctan2(p[:, 1], p[:, 0])
    az = {"radial": phi, "azimuthal": phi + np.pi / 2, "fixed": np.zeros_like(phi),
          "swirl": phi + np.pi * np.sin(2 * np.pi * 20 * p[:, 0])
          * np.sin(2 * np.pi * 20 * p[:, 1])}[field]
    a = np.column_stack([np.cos(az), np.sin(az), np.zeros_like(az)])
    ref = a - np.sum(a * n, 1, keepdims=True) * n
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    assert np.max(np.abs(ref - tg)) < 1e-4


def test_grazing_wide_view_does_not_divide_by_zero():
    """A scene the isotropic stack search proposed (camera 1.4 degrees above the horizon at
    0.31 m, field of view 90 degrees): the safe step of a ray far above the surface divided by
    zero in floating point (sqrt(dg^2 + 2 mq g) rounded to dg).  It renders now, and the
    tables of the shipped recipes did not change (their digests were compared before and
    after the fix)."""
    from brdfdiff.precompute.build import build_table
    from brdfdiff.precompute.scene import Scene
    from brdfdiff.tables.direction_table import Recipe

    scene = Scene(rv=0.30615, theta_v=88.57472, phi_v=61.54416, ri=7.33934, theta_i=37.87419,
                  phi_i=246.39518)
    surface = {"s": 0.01323, "nu": 13.452, "m": 3.0, "R": 7.21937, "hs": 0.67079}
    table = build_table(Recipe("grazing", "waves", surface, scene, 160, 120, "radial", 90.0),
                        grid=128)
    assert 0.0 < table.coverage_iso <= 1.0 and 0.0 <= table.dark_fraction <= 1.0
