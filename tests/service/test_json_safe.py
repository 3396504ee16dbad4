"""The one convention for numbers JSON cannot hold (brdfdiff.json_safe)."""

from __future__ import annotations

import json
import math

import numpy as np

from brdfdiff.json_safe import json_float, json_safe


def test_non_finite_numbers_become_strings_and_numpy_scalars_python_numbers():
    doc = {"a": math.inf, "b": (-math.inf, math.nan, 1.5), 3: np.float32(0.25),
           "n": np.int64(7), "t": True, "none": None, "nested": [{"x": np.float64(np.inf)}]}
    out = json_safe(doc)
    assert out == {"a": "inf", "b": ["-inf", "nan", 1.5], "3": 0.25, "n": 7, "t": True,
                   "none": None, "nested": [{"x": "inf"}]}
    assert type(out["n"]) is int and type(out["3"]) is float
    json.dumps(out, allow_nan=False)  # strict JSON
    assert [json_float(v) for v in (1, -math.inf)] == [1.0, "-inf"]


def test_every_document_uses_it():
    """The compare result, the gate report and the sensitivity summary: the same strings."""
    from brdfdiff.gate import reports
    from brdfdiff.results import SurfaceResult

    s = SurfaceResult(name="x", metrics={"psnr": math.inf}, metric_info={}, maps={},
                      reference_linear=None, test_linear=None, reference_display=None,
                      test_display=None, timings_ms={}, table={})
    assert s.to_json()["metrics"]["psnr"] == "inf"
    assert reports._safe({"psnr": math.inf, "x": math.nan}) == {"psnr": "inf", "x": "nan"}
