"""Sensitivity of image metrics to BRDF degradations, per surface (HFM16 Sections 5.1, 5.2, 8).

The experiment of the paper's Fig. 15, on materials we can ship: six analytic lobe sums (three
isotropic, three anisotropic, :data:`MATERIALS`) are tabulated in the UTIA layout
``(3, 6, 48, 6, 48)`` (15 deg theta / 7.5 deg phi steps), degraded by the three Section 5.1
filters at five levels each (:data:`FILTER_LEVELS`; flattening only on anisotropic materials, as
in the paper), and every (reference, degraded) pair is compared on every surface with every
available metric.

* **Reference** = the UTIA-tabulated material (filter level 0), read back through the same
  :class:`~brdfdiff.brdf.measured.utia.UTIABRDF` interpolation as the test, so the tabulation error
  cancels; **test** = the filtered table.
* **Response** of a metric = ``|value - identity|`` where ``identity`` is the value for identical
  images (:func:`identity_value`: 0 for "lower is more similar" metrics, 1 for SSIM / MS-SSIM,
  10 for VDP). PSNR is infinite for identical images, so its response is the display MSE
  ``10 ** (-PSNR / 10)`` it is computed from.
* **Sensitivity ratio** of surface ``S`` for metric ``m`` (:func:`sensitivity_ratios`)::

      ratio(S, m) = mean_{material, filter, level > 0} response(S, m)
                    / mean_{material, filter, level > 0} response(sphere, m)

  i.e. how many times larger the metric's average departure from "identical" is on ``S`` than
  on the sphere, for the same set of degradations. The paper reports 2-3x for its optimized
  surfaces and pixel-wise metrics.

The work is split into one task per (material, filter, level), run in worker processes
(:func:`run_experiment`); every task is deterministic and rows are emitted in a fixed order, so
the result does not depend on the number of workers.

Modules
-------
definitions
    Materials, filters and levels, :class:`Task`, available metrics, a metric's response.
run
    :func:`run_task` and :func:`run_experiment` (workers behind the executor seam).
analysis
    :func:`sensitivity_ratios` and :func:`visible_fraction_medians`.
report
    CSV, plot and summary outputs.
"""


from .analysis import sensitivity_ratios, visible_fraction_medians
from .definitions import (
    ANISOTROPIC_ONLY,
    BASELINE_SURFACE,
    CSV_FIELDS,
    FILTER_LEVELS,
    ISOTROPIC_DOMAIN,
    MATERIALS,
    MS_SSIM_MIN_SIDE,
    OPTIMIZED_SURFACES,
    VISIBLE_FRACTION,
    Task,
    available_metrics,
    identity_value,
    make_tasks,
    response,
    tabulate_material,
)
from .report import read_csv, summary_markdown, write_csv, write_plot, write_summary
from .run import run_experiment, run_task

__all__ = [
    "MATERIALS",
    "FILTER_LEVELS",
    "ANISOTROPIC_ONLY",
    "OPTIMIZED_SURFACES",
    "BASELINE_SURFACE",
    "VISIBLE_FRACTION",
    "ISOTROPIC_DOMAIN",
    "CSV_FIELDS",
    "MS_SSIM_MIN_SIDE",
    "Task",
    "available_metrics",
    "identity_value",
    "response",
    "tabulate_material",
    "make_tasks",
    "run_task",
    "run_experiment",
    "sensitivity_ratios",
    "visible_fraction_medians",
    "write_csv",
    "read_csv",
    "write_plot",
    "summary_markdown",
    "write_summary",
]
