"""Baseline files: the metric values of an accepted run, to detect regressions.

Format (JSON, written atomically)::

    {
      "format": "brdfdiff-baseline", "version": 1, "brdfdiff": "0.1.0",
      "pairs": {
        "PAIR NAME": {
          "reference": "...", "test": "...", "resolution": [W, H] or null, "region": "image",
          "surfaces": {"surface2": {"delta_e2000": 0.41, "ssim": 0.998, ...}}
        }
      }
    }

Non-finite values are stored as the strings ``"inf"``, ``"-inf"``, ``"nan"``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from brdfdiff.engine import version
from brdfdiff.errors import InvalidInput
from brdfdiff.infra.atomic import write_json_atomic
from brdfdiff.infra.files import read_text

__all__ = ["BASELINE_FORMAT", "load_baseline", "baseline_entry", "write_baseline", "read_raw_pairs"]

BASELINE_FORMAT = "brdfdiff-baseline"
_VERSION = 1


def _to_float(v, where: str) -> float:
    if isinstance(v, str) and v in ("inf", "-inf", "nan"):
        return float(v)
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise InvalidInput(f"{where}: expected a number, got {v!r}")
    return float(v)


def _jsonable(v: float):
    return v if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")


def load_baseline(path) -> dict:
    """Read a baseline file.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    dict
        ``{pair name: {"resolution", "region", "surfaces": {surface: {metric: float}}}}``.

    Raises
    ------
    ValueError
        Missing or unreadable file, invalid JSON, wrong format; the message names the file.
    """
    path = Path(path)
    text = read_text(path, "baseline",
                     not_found="baseline file not found (create it with --update-baseline)")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"{path}: invalid baseline JSON at line {exc.lineno} column "
                         f"{exc.colno}: {exc.msg}") from None
    if not isinstance(doc, dict) or doc.get("format") != BASELINE_FORMAT:
        raise InvalidInput(f"{path}: not a brdfdiff baseline (expected \"format\": "
                         f"\"{BASELINE_FORMAT}\")")
    if doc.get("version") != _VERSION:
        raise InvalidInput(f"{path}: unsupported baseline version {doc.get('version')!r}")
    pairs = doc.get("pairs")
    if not isinstance(pairs, dict):
        raise InvalidInput(f"{path}: baseline has no \"pairs\" object")
    out = {}
    for name, entry in pairs.items():
        where = f"{path}: pair {name!r}"
        if not isinstance(entry, dict) or not isinstance(entry.get("surfaces"), dict):
            raise InvalidInput(f"{where}: expected {{\"surfaces\": {{...}}}}")
        surfaces = {}
        for sname, values in entry["surfaces"].items():
            if not isinstance(values, dict):
                raise InvalidInput(f"{where}: surface {sname!r}: expected metric values")
            surfaces[sname] = {k: _to_float(v, f"{where}: {sname}.{k}") for k, v in
                               values.items()}
        res = entry.get("resolution")
        out[name] = {"resolution": tuple(res) if res else None,
                     "region": entry.get("region", "image"), "surfaces": surfaces}
    return out


def baseline_entry(pair, surfaces: dict) -> dict:
    """The stored form of one pair's current values.

    Parameters
    ----------
    pair : PairSpec
    surfaces : dict of str -> dict of str -> float
        Surface -> metric values.
    """
    return {
        "reference": pair.reference_label,
        "test": pair.test_label,
        "resolution": list(pair.resolution) if pair.resolution else None,
        "region": pair.region,
        "surfaces": {s: {k: _jsonable(float(v)) for k, v in vals.items()}
                     for s, vals in surfaces.items()},
    }


def write_baseline(path, entries: dict, keep: dict | None = None) -> Path:
    """Write a baseline atomically, merging into the pairs already stored.

    Parameters
    ----------
    path : str or Path
    entries : dict
        Pair name -> :func:`baseline_entry` of this run (replaces a stored entry).
    keep : dict, optional
        Raw ``"pairs"`` of the existing file; entries of pairs not in this run are kept.

    Returns
    -------
    pathlib.Path
    """
    pairs = dict(keep or {})
    pairs.update(entries)
    doc = {"format": BASELINE_FORMAT, "version": _VERSION, "brdfdiff": version(),
           "pairs": pairs}
    return write_json_atomic(path, doc)


def read_raw_pairs(path) -> dict:
    """The raw ``"pairs"`` object of an existing baseline, or ``{}`` when there is none."""
    path = Path(path)
    if not path.is_file():
        return {}
    load_baseline(path)  # validate
    return json.loads(path.read_text(encoding="utf-8"))["pairs"]
