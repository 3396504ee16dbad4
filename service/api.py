"""The public Python API of brdfdiff: ``import brdfdiff`` and call these.

Everything here is a thin layer over the engine (:mod:`brdfdiff.engine`), the BRDF layer
(:mod:`brdfdiff.brdf`), the gate (:mod:`brdfdiff.gate`) and the offline stage
(:mod:`brdfdiff.precompute`): it turns what a Python caller has at hand (spec dicts, file
paths, BRDF objects, plain functions) into what those layers take, and checks every argument
so that bad input raises an exception that names the argument, never a crash deeper down.

Example (executed by ``tests/service/test_python_api.py`` as the README's "Python" section)::

    import numpy as np
    import brdfdiff

    def my_decoder(theta_i, phi_i, theta_o, phi_o):          # a user BRDF: (N,) -> (N, 3)
        rho = np.array([0.5, 0.4, 0.3])
        return np.broadcast_to(rho / np.pi, (len(theta_i), 3))

    result = brdfdiff.compare({"model": "lambert", "params": {"albedo": [0.5, 0.4, 0.3]}},
                              my_decoder, surfaces=["surface2"], resolution=(160, 120))
    result.surfaces["surface2"].metrics["delta_e2000"]     # ~0: the same BRDF
    result.to_json()                                      # as `brdfdiff compare --json`
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path

import numpy as np

from brdfdiff import engine
from brdfdiff.batch import BatchResult
from brdfdiff.blindspot import DOMAIN_CHOICES
from brdfdiff.brdf import BRDF, BRDFError, parse_material
from brdfdiff.brdf import load_brdf as _load_brdf
from brdfdiff.brdf.conventions import CONVENTIONS, convention_arguments
from brdfdiff.brdf.isotropy import rotation_test
from brdfdiff.errors import InvalidInput, NotFound
from brdfdiff.gate.config import GateConfig, load_config
from brdfdiff.gate.executor import make_executor
from brdfdiff.gate.pairing import single_pair
from brdfdiff.gate.runner import run_gate
from brdfdiff.gate.thresholds import Rules, limits_from
from brdfdiff.metrics.base import IMPLEMENTATION_CHOICES
from brdfdiff.progress import Progress
from brdfdiff.reprs import clip
from brdfdiff.results import CompareResult
from brdfdiff.table_store import TableStore, default_store
from brdfdiff.tables.schema import TableError
from brdfdiff.tables.stackfile import read_any_table
from brdfdiff.validation import check_choice, check_resolution, names
from brdfdiff.warmup import warm

__all__ = ["compare", "compare_batch", "render", "check", "rank_surfaces", "load_brdf",
           "parse_brdf", "list_tables", "load_table", "build_table", "warmup", "UserBRDF",
           "user_brdf", "CompareResult", "BatchResult", "BRDFError"]


# ---------------------------------------------------------------------------------- BRDFs
class UserBRDF(BRDF):
    """A BRDF given as Python code: a function, or any object with a vectorised ``evaluate``.

    Parameters
    ----------
    fn : callable
        Returns linear RGB ``f_r`` in 1/sr (no cosine factor) of shape (N, 3), for N direction
        pairs given as ``convention`` says; the arguments are float32 arrays in radians (or
        unit vectors), local frame ``z`` = normal, ``x`` = tangent, ``y = z x x``,
        ``phi = atan2(y, x)`` (:mod:`brdfdiff.brdf.conventions`).  The output may be anything
        numpy converts: an ndarray, an object with ``__array__``, or one with ``__dlpack__``
        and ``__dlpack_device__`` on the CPU (a torch or JAX CPU tensor; read by
        ``np.from_dlpack`` without a copy); float16, float32 or float64.  brdfdiff depends on
        no array library.
    convention : {"spherical", "cartesian", "rusinkiewicz"}
        The arguments ``fn`` takes (:mod:`brdfdiff.brdf.conventions`):
        ``"spherical"`` (default) ``fn(theta_i, phi_i, theta_o, phi_o)``, (N,) each, ``i``
        toward the light, ``o`` toward the viewer; ``"cartesian"`` ``fn(wi, wo)``, unit
        vectors (N, 3), ``wi`` toward the light, ``wo`` toward the viewer, both pointing away
        from the surface; ``"rusinkiewicz"`` ``fn(theta_h, theta_d, phi_d)`` (MERL's
        half/difference angles, Rusinkiewicz 1998; ``phi_d`` in [0, 2 pi)), or
        ``fn(theta_h, phi_h, theta_d, phi_d)`` when declared ``isotropic=False``.  The
        conversions are vectorised numpy, in float32 for brdfdiff's float32 angles (README:
        at 640x480, about 7 and 14 % of a 6-21-21-3 float32 MLP's time).
    name : str
        Shown in results and error messages.
    field : str
        The argument this BRDF came from (``"reference"``, ``"test"``), named in errors.
    isotropic : bool, optional
        Whether it depends on (theta_i, theta_o, |phi_i - phi_o|) only.  ``False`` is taken as
        declared.  ``True`` is checked by the rotation test
        (:func:`brdfdiff.brdf.isotropy.rotation_test`: 2,048 random direction pairs, each
        turned jointly about the normal by 4 random angles; the change is judged against the
        BRDF's own scale, the 99th percentile of its values, with tolerance 1e-3 plus 32 eps
        of its output dtype, so float32 and float16 networks isotropic by construction pass,
        and a GGX with ``alpha_y`` 2.2e-4 above ``alpha_x`` does not); a BRDF that fails it
        raises :class:`BRDFError` naming ``field`` when :attr:`isotropic` is first read.  Not
        given (None), the rotation test decides.  A function or object passed to
        :func:`compare` may carry the declaration, and the convention, as its own
        ``isotropic`` and ``convention`` attributes.

    Notes
    -----
    The output is checked on every call: shape (N, 3), real, finite and non-negative; anything
    else raises :class:`BRDFError` naming ``field``.  A user BRDF has no cache key, so the
    engine never reuses its render (a function may change between calls).
    :attr:`isotropy_test` is the rotation test's record (the measured change, the tolerance
    and ``close`` when they are within a factor of 3), which the comparison's
    reproducibility record carries (``reproducibility["blind_spot"]["isotropy"]``).
    """

    def __init__(self, fn: Callable, name: str = "user", field: str = "brdf",
                 isotropic: bool | None = None, convention: str = "spherical"):

        if isotropic is not None and not isinstance(isotropic, bool | np.bool_):
            raise TypeError(f"{field}: isotropic must be True, False or None, got "
                            f"{type(isotropic).__name__}")
        if convention not in CONVENTIONS:
            raise InvalidInput(f"{field}: convention must be one of "
                               f"{', '.join(map(repr, CONVENTIONS))}, got {convention!r}")
        self._fn = fn
        self.name = name
        self.field = field
        self.convention = convention
        self._declared = None if isotropic is None else bool(isotropic)
        self._isotropy: tuple[bool, str] | None = None
        self._test_record: dict | None = None

    @property
    def isotropic(self) -> bool:
        """See the class docstring (decided on first use, then kept)."""
        return self._decide()[0]

    @property
    def isotropy_basis(self) -> str:
        """``"declared"`` or ``"rotation test"``."""
        return self._decide()[1]

    @property
    def isotropy_test(self) -> dict | None:
        """The record of the rotation test (:meth:`brdfdiff.brdf.isotropy.RotationTest.record`:
        ``change``, ``tolerance``, ``close``, ...), or None when ``isotropic=False`` was
        declared (no test runs)."""
        self._decide()
        return None if self._test_record is None else dict(self._test_record)

    def _decide(self) -> tuple[bool, str]:
        if self._isotropy is None:
            if self._declared is False:
                self._isotropy = (False, "declared")
            else:
                test = rotation_test(self._evaluate_native)
                self._test_record = test.record()
                if self._declared and not test.isotropic:
                    raise BRDFError(
                        f"{self.field}: {self.name} is declared isotropic=True, but turning "
                        f"both directions about the normal changes its value by up to "
                        f"{100 * test.worst:.3g} % of its scale (tolerance "
                        f"{100 * test.tolerance:.3g} %)")
                self._isotropy = (test.isotropic,
                                  "declared" if self._declared else "rotation test")
        return self._isotropy

    def evaluate(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        return self._evaluate_native(theta_i, phi_i, theta_o, phi_o).astype(np.float32,
                                                                            copy=False)

    def _evaluate_native(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        """The checked output in the dtype ``fn`` computed it in (float16, 32 or 64)."""

        n = len(theta_i)
        args = convention_arguments(self.convention, self._declared, theta_i, phi_i,
                                    theta_o, phi_o)
        try:
            out = self._fn(*args)
        except Exception as exc:  # the user's code: say where it failed
            raise BRDFError(f"{self.field}: {self.name}.evaluate raised "
                            f"{type(exc).__name__}: {exc}") from exc
        arr = self._as_array(out, n)
        if arr.shape != (n, 3):
            raise BRDFError(f"{self.field}: {self.name}.evaluate returned shape "
                            f"{arr.shape}, expected ({n}, 3)")
        if not np.isfinite(arr).all():
            raise BRDFError(f"{self.field}: {self.name}.evaluate returned non-finite values")
        if (arr < 0).any():
            raise BRDFError(f"{self.field}: {self.name}.evaluate returned negative values "
                            f"(a BRDF is >= 0)")
        return arr

    def _as_array(self, out, n: int) -> np.ndarray:
        """``out`` as a real floating ndarray: as it is, through DLPack (``np.from_dlpack``,
        no copy) or ``np.asarray`` (``__array__``, sequences)."""
        what = f"{self.field}: {self.name}.evaluate returned"
        if not isinstance(out, np.ndarray) and hasattr(out, "__dlpack__"):
            try:
                out = np.from_dlpack(out)
            # a device array, or a producer numpy cannot read: the user's output, said
            except (BufferError, RuntimeError, TypeError, ValueError) as exc:  # wholesale-ok
                device = getattr(out, "__dlpack_device__", lambda: "?")
                try:
                    device = device()
                except Exception:  # wholesale-ok: only for the message
                    device = "?"
                raise BRDFError(f"{what} {type(out).__name__} that numpy cannot read through "
                                f"DLPack (device {device}): {exc}; return a CPU array "
                                f"(e.g. tensor.cpu())") from None
        try:
            arr = np.asarray(out)
            if arr.dtype.kind not in "fc":
                arr = arr.astype(np.float64)
        except (TypeError, ValueError):  # wholesale-ok: np.asarray of the user's output
            raise BRDFError(f"{what} {type(out).__name__}, expected a numeric array of shape "
                            f"({n}, 3)") from None
        if arr.dtype.kind == "c":
            raise BRDFError(f"{what} complex values (dtype {arr.dtype}), expected real ones")
        return arr

    def describe(self) -> dict:
        if self.convention == "spherical":
            return {"kind": "user", "name": self.name}
        return {"kind": "user", "name": self.name, "convention": self.convention}

    def __repr__(self) -> str:
        """``<UserBRDF NAME: FIELD, function MODULE.QUALNAME>`` (one line; does not run the
        rotation test that :attr:`isotropic` may run)."""
        import inspect


        fn = self._fn
        what = getattr(fn, "__qualname__", None) or type(fn).__qualname__
        module = getattr(fn, "__module__", None) or type(fn).__module__
        kind = ("method" if inspect.ismethod(fn) else "function" if inspect.isfunction(fn)
                else "callable")
        declared = "" if self._declared is None else f", declared isotropic={self._declared}"
        if self.convention != "spherical":
            declared += f", convention={self.convention}"
        return clip(f"<UserBRDF {self.name}: {self.field}, {kind} {module}.{what}{declared}>",
                    200)


def _as_brdf(source, field: str) -> BRDF:
    """The BRDF of ``source`` (see :func:`compare`), errors naming ``field``."""
    if isinstance(source, BRDF):
        return source
    if isinstance(source, Mapping | str | os.PathLike):  # what the BRDF loader reads
        return _load_brdf(dict(source) if isinstance(source, Mapping) else source, field)
    evaluate = getattr(source, "evaluate", None)
    declared = getattr(source, "isotropic", None)
    convention = getattr(source, "convention", None) or "spherical"
    if callable(evaluate):
        return UserBRDF(evaluate, getattr(source, "name", type(source).__name__), field,
                        isotropic=declared, convention=convention)
    if callable(source):
        return UserBRDF(source, getattr(source, "__name__", "user"), field, isotropic=declared,
                        convention=convention)
    raise TypeError(f"{field}: expected a spec dict, a file path, a BRDF, a function or an "
                    f"object with evaluate(theta_i, phi_i, theta_o, phi_o), got "
                    f"{type(source).__name__}")


def user_brdf(fn, *, convention: str = "spherical", isotropic: bool | None = None,
              name: str | None = None) -> UserBRDF:
    """A user BRDF: a decoder function (or an object with ``evaluate``) and how it is called.

    Parameters
    ----------
    fn : callable or object with ``evaluate``
        Returns ``f_r`` (N, 3) in 1/sr, no cosine factor (:class:`UserBRDF`).
    convention : {"spherical", "cartesian", "rusinkiewicz"}
        ``fn(theta_i, phi_i, theta_o, phi_o)``; ``fn(wi, wo)`` with (N, 3) local unit vectors
        (``z`` normal, ``x`` tangent; ``wi`` toward the light, ``wo`` toward the viewer, both
        away from the surface); or ``fn(theta_h, theta_d, phi_d)`` (``fn(theta_h, phi_h,
        theta_d, phi_d)`` with ``isotropic=False``), MERL's Rusinkiewicz (1998) angles; all
        in radians, float32 (:mod:`brdfdiff.brdf.conventions` states the frames).
    isotropic : bool, optional
        As :class:`UserBRDF`: False is taken as said, True is checked by the rotation test,
        None lets the rotation test decide.
    name : str, optional
        Shown in results and errors (default the function's or the object's name).

    Returns
    -------
    UserBRDF
        Pass it to :func:`compare`, :func:`render`, :func:`check`.

    Examples
    --------
    >>> brdf = user_brdf(lambda wi, wo: np.full((len(wi), 3), 0.5 / np.pi),
    ...                  convention="cartesian", name="lambert")
    """
    evaluate = getattr(fn, "evaluate", None)
    if callable(evaluate):
        default = getattr(fn, "name", type(fn).__name__)
        fn = evaluate
    elif callable(fn):
        default = getattr(fn, "__name__", "user")
    else:
        raise TypeError(f"fn: expected a function or an object with evaluate(), got "
                        f"{type(fn).__name__}")
    return UserBRDF(fn, name or default, "brdf", isotropic=isotropic, convention=convention)


def load_brdf(source) -> BRDF:
    """Load a BRDF: a measured file, a JSON spec (dict, string or ``@file.json``), a BRDF.

    Parameters
    ----------
    source : str, os.PathLike, dict or BRDF
        A MERL ``.binary``, UTIA ``.bin``, RGL ``.bsdf`` or brdfdiff ``.h5`` grid file (format
        detected from the content); an analytic spec such as
        ``{"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}`` (models and their
        parameters: ``GET /v1/models`` or :func:`brdfdiff.brdf.model_schemas`); a function or
        an object with ``evaluate`` (wrapped as a :class:`UserBRDF`).

    Returns
    -------
    BRDF
        ``evaluate(theta_i, phi_i, theta_o, phi_o) -> (N, 3)`` float32 in 1/sr.

    Raises
    ------
    BRDFError
        Unreadable or invalid file or spec; the message names the file or the spec field.
    """
    return _as_brdf(source, "source")


def parse_brdf(spec: Mapping | str) -> BRDF:
    """Parse an analytic BRDF spec (a dict, or its JSON text) into a BRDF.

    Raises
    ------
    BRDFError
        Naming the field, e.g. ``"lobes[1].params.alpha_x: 3 outside [0.001, 1]"``.
    """
    if isinstance(spec, str):
        try:
            spec = json.loads(spec)
        except json.JSONDecodeError as exc:
            raise BRDFError(f"spec: invalid JSON at column {exc.colno}: {exc.msg}") from None
    if not isinstance(spec, Mapping):
        raise BRDFError(f"spec: expected an object, got {type(spec).__name__}")
    return parse_material(dict(spec))


# ------------------------------------------------------------------------------- arguments
def _store(tables):

    if tables is None:
        return default_store()
    if isinstance(tables, TableStore):
        return tables
    if isinstance(tables, str | os.PathLike):
        return TableStore(tables)
    raise TypeError(f"tables: expected a directory or a TableStore, got {type(tables).__name__}")


def _surface_error(exc: NotFound, field: str = "surfaces") -> NotFound:
    text = str(exc)
    return exc if text.startswith(f"{field}:") else NotFound(f"{field}: {text}", kind="surface")


# ------------------------------------------------------------------------------ comparing
def compare(reference, test, surfaces=None, metrics=None, maps=None, resolution=None, *,
            region: str = "image", tables=None, implementation: str = "fast",
            blind_spot: bool = True, blind_spot_domain: str = "auto") -> CompareResult:
    """Compare two BRDFs on the optimized test surfaces (HFM16): metrics, maps, images.

    Parameters
    ----------
    reference, test
        Each one of: an analytic spec dict (``{"model": "ggx", "params": {...}}``); a path to a
        measured file (MERL, UTIA, RGL, brdfdiff ``.h5`` grid) or a ``.json`` spec; a
        :class:`~brdfdiff.brdf.BRDF`; a *user BRDF*: a function
        ``f(theta_i, phi_i, theta_o, phi_o) -> (N, 3)`` or any object with such an
        ``evaluate`` method (linear RGB, 1/sr, no cosine factor; angles in radians).
    surfaces : str or list of str, optional
        Table or stack names (:func:`list_tables`); default: the one that sees most of the
        pair's domain at about the paper's cost, waves-iso for an isotropic pair, waves
        otherwise (:mod:`brdfdiff.surface_choice`; ``reproducibility["surface_choice"]``
        says which and why; ``["surface2"]`` is the paper's).
    metrics : str or list of str, optional
        Metric names (``GET /v1/metrics``); default rmse, psnr, delta_e2000, ssim, c_ssim.
    maps : str or list of str, optional
        Per-pixel difference maps to keep in the result (:data:`brdfdiff.maps.MAP_NAMES`).
    resolution : (int, int) or "WxH", optional
        Table size in pixels (default: each recipe's, 640x480); built on first use.
    region : {"image", "lit"}
        Metrics over the whole image (as the paper) or over the lit pixels only.
    tables : path or TableStore, optional
        Where tables are read and built (default: ``$BRDFDIFF_TABLES`` or the user cache).
    implementation : {"fast", "reference"}
        Metric implementations: ours, or the libraries' (scikit-image, colour-science,
        flip-evaluator, numpy); each metric's record says which ran.
    blind_spot : bool
        Also report what share of the BRDF difference over the whole domain each surface sees
        (``result.surfaces[name].blind_spot``; :mod:`brdfdiff.blindspot`).
    blind_spot_domain : {"auto", "4d", "isotropic"}
        The cells that report counts: ``"auto"`` (default) the 1,183 cells of the isotropic
        domain when both BRDFs are isotropic (:attr:`BRDF.isotropic`), else the 13^4 onion
        cells of the full 4D domain; ``blind_spot.domain`` says which, and
        ``result.reproducibility["blind_spot"]["isotropy"]`` how each side was decided.

    Returns
    -------
    CompareResult
        ``result.surfaces[name].metrics`` (dict of floats), ``.maps`` (arrays (H, W)),
        ``.reference_linear`` / ``.test_linear`` (H, W, 3) radiance; ``result.to_json()`` is
        the document of ``brdfdiff compare --json``.

    Raises
    ------
    BRDFError
        A BRDF could not be read or parsed, or a user BRDF returned a bad array (the message
        starts with ``reference:`` or ``test:``).
    TypeError, ValueError, LookupError
        A bad argument, named in the message (unknown surface, metric, map or resolution).
    """

    ref = _as_brdf(reference, "reference")
    tst = _as_brdf(test, "test")
    # the request is checked once, by engine.compare (brdfdiff.request.CompareRequest)
    return engine.compare(ref, tst, surfaces=names(surfaces, "surfaces"),
                          metrics=names(metrics, "metrics"), maps=names(maps, "maps"),
                          resolution=check_resolution("resolution", resolution), region=region,
                          store=_store(tables), implementation=implementation,
                          blind_spot=blind_spot, blind_spot_domain=blind_spot_domain)


def compare_batch(reference, tests, surfaces=None, metrics=None, resolution=None,
                  labels=None, *, maps=None, region: str = "image", tables=None,
                  implementation: str = "fast", blind_spot: bool = True,
                  blind_spot_domain: str = "auto", reference_cache=None,
                  progress: bool | None = None) -> BatchResult:
    """Compare one reference with many tests: one table (the Python ``/v1/compare/batch``).

    The reference is read, shaded and its display side prepared once and reused for every
    test (:func:`brdfdiff.engine.compare_many`), and the other tests are compared two at a
    time, each on its share of numba's threads (:func:`brdfdiff.engine.batch_workers`; one at
    a time where numba has one thread); each test's result is the one :func:`compare` gives
    for that pair.

    Parameters
    ----------
    reference
        Any BRDF form :func:`compare` accepts.
    tests : sequence
        The tests, in order, each any BRDF form :func:`compare` accepts (errors name
        ``tests[i]``).
    surfaces, metrics, resolution
        As for :func:`compare` (surfaces None: the engine's default).
    labels : sequence of str, optional
        A name per test for the table's ``test`` column (default: each test BRDF's label,
        e.g. ``ggx(alpha_x=0.2, alpha_y=0.2)`` or ``user BRDF decoder``).
    maps, region, tables, implementation, blind_spot, blind_spot_domain
        As for :func:`compare`.
    reference_cache : brdfdiff.reference_cache.ReferenceCache, optional
        Where the prepared reference is kept (default: the engine's process-wide cache; a
        disabled one is replaced by a private cache for this call, so the reference is still
        prepared once).
    progress : bool, optional
        Draw a progress bar (default: where one can be seen, :func:`brdfdiff.progress.
        interactive`); the start and end are logged on ``brdfdiff`` either way.

    Returns
    -------
    BatchResult
        ``to_records()``, ``to_csv()``, ``to_pandas()`` (pandas installed); one row per test
        and surface with its metrics and ``visible_fraction``; ``results[i]`` is the
        :class:`CompareResult` of test ``i``.

    Raises
    ------
    BRDFError
        A BRDF could not be read (the message starts with ``reference:`` or ``tests[i]:``).
    TypeError, ValueError, LookupError
        A bad argument, named in the message.
    Exception
        A comparison that failed: the first failing test's error, with a note naming it
        (``tests[i]``); the tests after it are not compared.

    Notes
    -----
    A reference that is a user BRDF (a function) has no cache key, so it is shaded again for
    every test (:class:`UserBRDF`); give it as a spec, a file or a BRDF object to have it
    prepared once.
    """

    if isinstance(tests, Mapping | str | os.PathLike | BRDF) or callable(tests) or \
            not hasattr(tests, "__iter__"):
        raise TypeError(f"tests: expected a sequence of BRDFs, got {type(tests).__name__}")
    tests = list(tests)
    if not tests:
        raise InvalidInput("tests: no test given")
    if labels is not None and (isinstance(labels, str) or len(labels) != len(tests)):
        got = "a string" if isinstance(labels, str) else f"{len(labels)}"
        raise InvalidInput(f"labels: expected one label per test ({len(tests)}), got {got}")
    ref = _as_brdf(reference, "reference")
    loaded = [_as_brdf(t, f"tests[{i}]") for i, t in enumerate(tests)]
    options = {"surfaces": names(surfaces, "surfaces"), "metrics": names(metrics, "metrics"),
               "maps": names(maps, "maps"),
               "resolution": check_resolution("resolution", resolution),
               "region": region, "store": _store(tables), "implementation": implementation,
               "blind_spot": blind_spot, "blind_spot_domain": blind_spot_domain}
    with Progress("comparing tests", len(loaded), "test", bar=progress) as bar:
        # one call: compare_many prepares the reference once for all the tests, then compares
        # two tests at once (engine.batch_workers); the bar steps per test, in order
        results = engine.compare_many(
            ref, loaded, reference_cache=reference_cache, workers=None,
            on_done=lambda k: bar.step(labels[k] if labels is not None else f"test {k}"),
            **options)
    return BatchResult(results, labels)


def rank_surfaces(reference, test, surfaces=None, resolution=None, *, tables=None,
                  blind_spot_domain: str = "auto") -> list[dict]:
    """Rank tables and stacks by how much of this pair's BRDF difference each one sees.

    No rendering: one integral over the domain and each table's histogram
    (:func:`brdfdiff.engine.rank_surfaces`).

    Parameters
    ----------
    reference, test
        Any BRDF form :func:`compare` accepts.
    surfaces : str or list of str, optional
        Tables or stacks to rank (default: every one the store knows).
    resolution : (int, int) or "WxH", optional
    tables : path or TableStore, optional
    blind_spot_domain : {"auto", "4d", "isotropic"}
        As for :func:`compare`.

    Returns
    -------
    list of dict
        One row per surface, the best first: ``surface``, ``views``, ``domain``,
        ``coverage`` (of that domain), ``coverage_4d``, ``coverage_iso``,
        ``visible_fraction``, ``seen_error``, ``domain_error``, ``unseen_regions``, ``reason``.
    """

    ref = _as_brdf(reference, "reference")
    tst = _as_brdf(test, "test")
    try:
        return engine.rank_surfaces(ref, tst, surfaces=names(surfaces, "surfaces"),
                                    resolution=check_resolution("resolution", resolution),
                                    store=_store(tables),
                                    domain=blind_spot_domain)
    except NotFound as exc:
        raise _surface_error(exc) from None


def render(brdf, surface: str = "surface2", resolution=None, *, tables=None) -> np.ndarray:
    """Shade one BRDF on one surface: the linear image the comparison sees.

    Parameters
    ----------
    brdf
        Any BRDF form :func:`compare` accepts.
    surface : str
        Table name (default surface2).
    resolution : (int, int) or "WxH", optional
    tables : path or TableStore, optional

    Returns
    -------
    ndarray of shape (H, W, 3), float32
        Radiance ``f_r cos(theta_i) I / d^2`` (W m^-2 sr^-1, I = 1 W/sr) at lit pixels, 0
        elsewhere.  A stack gives its views stacked vertically.
    """

    b = _as_brdf(brdf, "brdf")
    if not isinstance(surface, str):
        raise TypeError(f"surface: expected a name, got {type(surface).__name__}")
    try:
        image, _ = engine.render(b, surface, check_resolution("resolution", resolution),
                                 store=_store(tables))
    except NotFound as exc:
        raise _surface_error(exc) from None
    return image


def _source_text(source, field: str) -> str:
    """A gate pair side as the gate takes it (path or inline JSON spec)."""
    if isinstance(source, Mapping):
        return json.dumps(dict(source))
    if isinstance(source, str | os.PathLike):
        return os.fspath(source)
    raise TypeError(f"{field}: check() takes file paths or spec dicts (its pairs run in "
                    f"worker processes), got {type(source).__name__}")


def check(reference=None, test=None, *, config=None, fail_above=None, fail_below=None,
          warn_above=None, warn_below=None, surfaces=None, metrics=None, resolution=None,
          region: str = "image", baseline=None, update_baseline: bool = False,
          workers: int = 1, implementation: str | None = None,
          blind_spot_domain: str | None = None):
    """Run the regression gate of ``brdfdiff check`` and return its report.

    Parameters
    ----------
    reference, test : str, os.PathLike or dict, optional
        One pair (file paths or spec dicts); or give ``config``.
    config : path, optional
        A ``brdfdiff.toml`` gate file (``docs/ci.md``) with any number of pairs.
    fail_above, fail_below, warn_above, warn_below : dict or str, optional
        Thresholds, e.g. ``{"delta_e2000": 2.0}`` or ``"delta_e2000=2,ssim=0.95"``.
    surfaces, metrics : list of str, optional
    resolution : (int, int) or "WxH", optional
    region : {"image", "lit"}
    baseline : path, optional
        Baseline JSON to compare with (or to write, with ``update_baseline``).
    workers : int
        Worker processes (1 = in this process).
    implementation : {"fast", "reference"}, optional
        Metric implementations (default: the config's, else fast).
    blind_spot_domain : {"auto", "4d", "isotropic"}, optional
        The cells of the blind-spot report (default: the config's, else auto; see
        :func:`compare`).

    Returns
    -------
    GateReport
        ``report.exit_code`` (0 pass, 1 fail), ``report.status``, ``report.pairs``; the
        JSON report is :func:`brdfdiff.gate.reports.report_json`.
    """

    # the request's own checks (brdfdiff.request), the same words as compare gives
    if implementation is not None:
        check_choice("implementation", implementation, IMPLEMENTATION_CHOICES)
    if blind_spot_domain is not None:
        check_choice("blind_spot_domain", blind_spot_domain, DOMAIN_CHOICES)
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InvalidInput(f"workers: expected an integer >= 1, got {workers!r}")
    rules = Rules(fail_above=limits_from(fail_above, "fail_above"),
                  fail_below=limits_from(fail_below, "fail_below"),
                  warn_above=limits_from(warn_above, "warn_above"),
                  warn_below=limits_from(warn_below, "warn_below"))
    overrides = {"surfaces": tuple(names(surfaces, "surfaces") or ()),
                 "resolution": check_resolution("resolution", resolution), "region": region,
                 "metrics": tuple(names(metrics, "metrics") or ()), "rules": rules,
                 "implementation": implementation, "blind_spot_domain": blind_spot_domain}
    if config is not None:
        if reference is not None or test is not None:
            raise InvalidInput("config: give either config or reference and test, not both")
        cfg = load_config(config, overrides)
    else:
        if reference is None or test is None:
            raise InvalidInput("reference, test: both are needed (or give config)")
        cfg = GateConfig(pairs=(single_pair(_source_text(reference, "reference"),
                                            _source_text(test, "test"), None, overrides),))
    if baseline is not None:
        cfg = replace(cfg, baseline=replace(cfg.baseline, file=Path(baseline),
                                            update=bool(update_baseline)))
    executor = make_executor(workers, len(cfg.pairs))
    try:
        return run_gate(cfg, executor)
    finally:
        executor.close()


# --------------------------------------------------------------------------------- tables
def list_tables(tables=None) -> list[dict]:
    """Every table and stack the recipes provide, and whether it is built.

    Returns
    -------
    list of dict
        ``{"name", "kind": "table" | "stack", "width", "height", "path", "built"}`` per
        recipe, shipped ones first.
    """
    store = _store(tables)
    out = []
    for name in store.names():
        w, h = store.default_size(name)
        path = store.path(name)
        out.append({"name": name, "kind": "stack" if store.is_stack(name) else "table",
                    "width": w, "height": h, "path": str(path), "built": path.is_file()})
    return out


def load_table(name_or_path, resolution=None, *, tables=None):
    """A direction table (or stack) by recipe name, built if missing, or read from a file.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        A recipe name (:func:`list_tables`) or the path of a table or stack ``.h5`` file.
    resolution : (int, int) or "WxH", optional
        For a name: the size (default the recipe's).

    Returns
    -------
    LoadedTable or StackTable
        ``.data`` (``theta_i``, ``phi_i``, ``theta_v``, ``phi_v`` (H, W) float32 radians,
        ``mask`` (H, W) uint8, ...) and ``.attrs`` (``tables/FORMAT.md``).
    """

    if isinstance(name_or_path, os.PathLike) or (
            isinstance(name_or_path, str) and name_or_path.endswith((".h5", ".hdf5"))):
        if resolution is not None:
            raise InvalidInput("resolution: only for a recipe name, not a file")
        try:
            return read_any_table(name_or_path)
        except TableError as exc:
            raise InvalidInput(f"name_or_path: {exc}") from None
    if not isinstance(name_or_path, str):
        raise TypeError(f"name_or_path: expected a name or a path, got "
                        f"{type(name_or_path).__name__}")
    try:
        return _store(tables).get(name_or_path, check_resolution("resolution", resolution))
    except NotFound as exc:
        raise NotFound(f"name_or_path: {exc.args[0] if exc.args else exc}") from None


def build_table(name: str, resolution=None, *, out=None) -> Path:
    """Build a table or stack from its recipe and write it (atomically) as HDF5.

    Parameters
    ----------
    name : str
        Recipe name (:func:`list_tables`).
    resolution : (int, int) or "WxH", optional
        Size in pixels (default the recipe's).
    out : path, optional
        Directory (default: ``$BRDFDIFF_TABLES`` or the user cache).  The file is
        ``NAME@WxH.h5`` at every size (the naming rule of ``tables/FORMAT.md``), the file
        ``compare`` and the other commands read.

    Returns
    -------
    pathlib.Path
        The file written.
    """

    if not isinstance(name, str):
        raise TypeError(f"name: expected a recipe name, got {type(name).__name__}")
    store = TableStore(out)
    size = check_resolution("resolution", resolution)
    try:
        store.recipe(name)
    except NotFound as exc:
        raise NotFound(f"name: {exc.args[0]}") from None
    path = store.path(name, size)
    store.directory.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)  # build anew, even when a table is there
    store.get(name, size)
    return path


def warmup(surfaces=None, resolution=None, *, tables=None, log=None) -> dict:
    """Compile every kernel and build the tables ahead of the first comparison.

    See :func:`brdfdiff.warmup.warm` (``brdfdiff warmup`` on the command line).
    """

    return warm(store=_store(tables), surfaces=names(surfaces, "surfaces"),
                resolution=check_resolution("resolution", resolution), log=log)
