"""Material specifications: validation of ``{"model": ..., "params": ...}`` dicts, lobe sums.

A material spec is either one lobe::

    {"model": "ggx", "params": {"alpha_x": 0.1, "alpha_y": 0.3, "f0": [0.9, 0.6, 0.3]}}

or a sum of lobes (each itself a spec; nesting is allowed)::

    {"lobes": [{"model": "lambert", "params": {"albedo": 0.3}},
               {"model": "ggx", "params": {"alpha_x": 0.2, "alpha_y": 0.2}}]}

An optional ``"name"`` (string) labels the material. Missing parameters take their defaults.
Errors raise :class:`~brdfdiff.brdf.base.BRDFError` whose message starts with the path of the
offending field, e.g. ``"lobes[1].params.alpha_x: 3.0 outside [0.001, 1]"``.
"""

from __future__ import annotations

import math

import numpy as np

from brdfdiff.reprs import block

from .base import BRDF, BRDFError, prepare_angles
from .models import MODELS, ParamSpec

__all__ = ["parse_material", "model_schemas", "LobeSum"]


class LobeSum(BRDF):
    """Sum of BRDF lobes, ``f_r = sum_k f_k``.

    Parameters
    ----------
    lobes : sequence of BRDF
        At least one lobe.
    name : str, optional
        Label; defaults to the lobe names joined by ``+``.
    """

    def __init__(self, lobes, name: str | None = None):
        if not lobes:
            raise BRDFError("lobes: a material needs at least one lobe")
        self.lobes = list(lobes)
        self.name = name or "+".join(lobe.name for lobe in self.lobes)
        # non-negative lobes: one anisotropic lobe makes the sum anisotropic
        kinds = [lobe.isotropic for lobe in self.lobes]
        self.isotropic = (False if any(k is False for k in kinds) else
                          True if all(k is True for k in kinds) else None)
        self.isotropy_basis = "lobes"

    def evaluate_planar(self, theta_i, phi_i, theta_o, phi_o) -> np.ndarray:
        angles = prepare_angles(theta_i, phi_i, theta_o, phi_o)
        total = self.lobes[0].evaluate_planar(*angles)
        for lobe in self.lobes[1:]:
            total += lobe.evaluate_planar(*angles)
        return total

    def describe(self) -> dict:
        """Return ``{"type": "sum", "name": ..., "lobes": [lobe.describe(), ...]}``."""
        return {"type": "sum", "name": self.name, "lobes": [lobe.describe() for lobe in self.lobes]}

    def __repr__(self) -> str:
        """``<LobeSum NAME: K lobes>`` and one line per lobe (at most 10 lines)."""
        k = len(self.lobes)
        return block(f"<LobeSum {self.name}: {k} lobe{'s' if k != 1 else ''}>",
                     [repr(lobe) for lobe in self.lobes], "more lobes")

    def cache_key(self) -> tuple | None:
        """``("sum", lobe keys...)``, or None when a lobe has no key."""
        keys = tuple(lobe.cache_key() for lobe in self.lobes)
        return None if any(k is None for k in keys) else ("sum",) + keys


def _fmt(value: float) -> str:
    return f"{value:g}"


def _check_number(path: str, value, spec: ParamSpec) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise BRDFError(f"{path}: expected a number, got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise BRDFError(f"{path}: {value} is not a finite number")
    if not (spec.min <= value <= spec.max):
        raise BRDFError(f"{path}: {value!r} outside [{_fmt(spec.min)}, {_fmt(spec.max)}]")
    return value


def _check_param(path: str, value, spec: ParamSpec):
    if spec.type == "number":
        return _check_number(path, value, spec)
    if isinstance(value, (list, tuple)):
        if len(value) != 3:
            raise BRDFError(f"{path}: a colour needs 1 or 3 numbers (linear RGB), got {len(value)}")
        return tuple(_check_number(f"{path}[{i}]", v, spec) for i, v in enumerate(value))
    v = _check_number(path, value, spec)
    return (v, v, v)


#: Deepest nesting of lobe sums in a spec (``{"lobes": [{"lobes": [...]}]}``: depth 2).
MAX_LOBE_DEPTH = 4
#: Most analytic lobes a spec may hold in all (each one is a full BRDF evaluation).
MAX_LOBES = 16


def _parse(spec, path: str, depth: int = 0, count: list | None = None) -> BRDF:
    count = [0] if count is None else count
    prefix = f"{path}." if path else ""
    if not isinstance(spec, dict):
        raise BRDFError(f"{path or 'spec'}: expected an object, got {type(spec).__name__}")
    name = spec.get("name")
    if name is not None and not isinstance(name, str):
        raise BRDFError(f"{prefix}name: expected a string, got {type(name).__name__}")
    if "lobes" in spec:
        extra = set(spec) - {"lobes", "name"}
        if extra:
            raise BRDFError(f"{prefix}{sorted(extra)[0]}: unknown key (a lobe sum has 'lobes' "
                            "and optional 'name')")
        lobes = spec["lobes"]
        if not isinstance(lobes, list) or not lobes:
            raise BRDFError(f"{prefix}lobes: expected a non-empty list of lobe specs")
        if depth >= MAX_LOBE_DEPTH:
            raise BRDFError(f"{prefix}lobes: lobe sums nested deeper than {MAX_LOBE_DEPTH} "
                            "levels")
        return LobeSum([_parse(lobe, f"{prefix}lobes[{k}]", depth + 1, count)
                        for k, lobe in enumerate(lobes)], name=name)
    extra = set(spec) - {"model", "params", "name"}
    if extra:
        raise BRDFError(f"{prefix}{sorted(extra)[0]}: unknown key (expected 'model', 'params', "
                        "'name' or 'lobes')")
    if "model" not in spec:
        raise BRDFError(f"{prefix}model: missing (or give 'lobes')")
    model = spec["model"]
    if not isinstance(model, str) or model not in MODELS:
        raise BRDFError(f"{prefix}model: unknown model {model!r} (known: "
                        f"{', '.join(sorted(MODELS))})")
    count[0] += 1
    if count[0] > MAX_LOBES:
        raise BRDFError(f"{path or 'spec'}: more than {MAX_LOBES} lobes in one spec")
    cls = MODELS[model]
    params = spec.get("params", {})
    if not isinstance(params, dict):
        raise BRDFError(f"{prefix}params: expected an object, got {type(params).__name__}")
    schema = {p.name: p for p in cls.schema}
    for key in params:
        if key not in schema:
            raise BRDFError(f"{prefix}params.{key}: unknown parameter of model {model!r} "
                            f"(known: {', '.join(schema)})")
    values = {}
    for pname, pspec in schema.items():
        raw = params.get(pname, pspec.default)
        values[pname] = _check_param(f"{prefix}params.{pname}", raw, pspec)
    problem = cls.energy_violation(values)
    if problem:
        raise BRDFError(f"{prefix}params: {problem}")
    brdf = cls(**values)
    if name:
        brdf.name = name
    return brdf


def parse_material(spec: dict) -> BRDF:
    """Build a BRDF from a material spec (see the module docstring).

    Parameters
    ----------
    spec : dict
        ``{"model": str, "params": dict}`` or ``{"lobes": [spec, ...]}``.

    Returns
    -------
    BRDF
        An :class:`~brdfdiff.brdf.models.AnalyticBRDF` or a :class:`LobeSum`.

    Raises
    ------
    BRDFError
        Unknown model or parameter, wrong type, NaN/Inf, value out of range, or a parameter
        combination that reflects more energy than it receives; the message names the field.
    """
    return _parse(spec, "")


def model_schemas() -> list[dict]:
    """Describe every analytic model for the HTTP layer.

    Returns
    -------
    list of dict
        One dict per model: ``{"name", "description", "reference", "params": [{"name", "type",
        "unit", "min", "max", "default", "doc"}, ...]}``; ``type`` is ``"number"`` or
        ``"color"`` (a colour accepts one number or a list of 3 linear RGB numbers).
    """
    return [{"name": cls.model, "description": cls.description, "reference": cls.reference,
             "params": [p.as_dict() for p in cls.schema]} for cls in MODELS.values()]
