"""One validated comparison request: every front end builds it, the engine trusts it.

The Python API, the ``brdfdiff`` command, the HTTP service and the gate all describe a
comparison with the same fields; :meth:`CompareRequest.build` checks each of them once, with
one wording per mistake (``"metrics: unknown metric 'bogus'; valid: rmse, ..."``), and
:func:`brdfdiff.engine.compare` takes the result without checking again.  The checks of the
single fields live in :mod:`brdfdiff.validation`, the floor below every front end.
Pure: no I/O (the known surface names are passed in).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass

from brdfdiff.blindspot import DOMAIN_CHOICES, MEASURES
from brdfdiff.errors import InvalidInput
from brdfdiff.metrics import DEFAULT_METRICS, MAPS, METRICS
from brdfdiff.metrics.base import IMPLEMENTATION_CHOICES
from brdfdiff.metrics.context import REGIONS
from brdfdiff.validation import (
    check_choice,
    check_names,
    check_resolution,
    check_samples,
    check_surfaces,
    unique_names,
)

__all__ = ["CompareRequest", "DEFAULT_SURFACES"]

#: The surfaces compared when none are named.
#: Surfaces compared when none is named: none here, the engine chooses per pair the one that
#: sees most of the pair's domain (:mod:`brdfdiff.surface_choice`).
DEFAULT_SURFACES: tuple[str, ...] = ()
@dataclass(frozen=True)
class CompareRequest:
    """A checked comparison: what to compare on, with which metrics, maps and options.

    Build it with :meth:`build`; its fields are then known to be valid.

    Attributes
    ----------
    surfaces : tuple of str
        Table or stack names; empty (the default): the engine chooses the one that sees most
        of the pair (:func:`brdfdiff.surface_choice.choose_surfaces`).
    metrics : tuple of str
        Metric names (default :data:`brdfdiff.metrics.DEFAULT_METRICS`); empty only with
        ``images_only``.
    maps : tuple of str
        Difference maps (:data:`brdfdiff.metrics.MAPS`).
    resolution : (int, int) or None
        Table size; None: each recipe's.
    region : {"image", "lit"}
    implementation : {"fast", "reference"}
    blind_spot : bool
    blind_spot_measure : {"log_luminance", "luminance"}
    blind_spot_samples : int
        1..16.
    blind_spot_domain : {"auto", "4d", "isotropic"}
    images_only : bool
        No metric: renders, maps and the blind spot only.
    """

    surfaces: tuple[str, ...] = DEFAULT_SURFACES
    metrics: tuple[str, ...] = ()
    maps: tuple[str, ...] = ()
    resolution: tuple[int, int] | None = None
    region: str = "image"
    implementation: str = "fast"
    blind_spot: bool = True
    blind_spot_measure: str = "log_luminance"
    blind_spot_samples: int = 1
    blind_spot_domain: str = "auto"
    images_only: bool = False

    @classmethod
    def build(cls, *, surfaces=None, metrics=None, maps=None, resolution=None,
              region: str = "image", implementation: str = "fast", blind_spot: bool = True,
              blind_spot_measure: str = "log_luminance", blind_spot_samples: int = 1,
              blind_spot_domain: str = "auto", images_only: bool = False,
              known_surfaces: Iterable[str] | Callable[[], Iterable[str]] | None = None,
              ) -> CompareRequest:
        """Check every field once and return the request.

        Parameters
        ----------
        surfaces, metrics, maps : sequence of str, optional
            None or empty: the defaults (no maps).
        resolution : (int, int), [int, int] or "WxH", optional
        region, implementation, blind_spot, blind_spot_measure, blind_spot_samples,
        blind_spot_domain, images_only
            See the attributes.
        known_surfaces : iterable of str, or a function returning one, optional
            The names a table store knows; None skips the existence check (the engine
            passes its store's).

        Raises
        ------
        InvalidInput
            A bad field, named first in the message (``field`` set).
        NotFound
            A surface the store does not know (``kind="surface"``).
        """
        names = unique_names("surfaces", surfaces) if surfaces else DEFAULT_SURFACES
        if known_surfaces is not None and names:
            check_surfaces(names, known_surfaces() if callable(known_surfaces)
                           else known_surfaces)
        if not isinstance(blind_spot, bool):
            raise InvalidInput(f"blind_spot: expected true or false, got {blind_spot!r}",
                               "blind_spot")
        return cls(
            surfaces=names,
            metrics=() if images_only else check_names("metrics", metrics or DEFAULT_METRICS,
                                                       list(METRICS), "metric"),
            maps=check_names("maps", maps or (), list(MAPS), "map"),
            resolution=check_resolution("resolution", resolution),
            region=check_choice("region", region, REGIONS),
            implementation=check_choice("implementation", implementation,
                                        IMPLEMENTATION_CHOICES),
            blind_spot=blind_spot,
            blind_spot_measure=check_choice("blind_spot_measure", blind_spot_measure, MEASURES),
            blind_spot_samples=check_samples("blind_spot_samples", blind_spot_samples),
            blind_spot_domain=check_choice("blind_spot_domain", blind_spot_domain,
                                           DOMAIN_CHOICES),
            images_only=bool(images_only),
        )

    @classmethod
    def from_json(cls, record: dict) -> CompareRequest:
        """The request a :meth:`to_json` record describes (read back from a file, so checked
        again by :meth:`build`).  A record written before a field existed gets the value then
        implied: ``blind_spot_domain`` ``"4d"``."""
        fields = ("surfaces", "metrics", "maps", "resolution", "region", "implementation",
                  "blind_spot", "blind_spot_measure", "blind_spot_samples", "images_only")
        return cls.build(**{k: record[k] for k in fields if k in record},
                         blind_spot_domain=record.get("blind_spot_domain", "4d"))

    def to_json(self) -> dict:
        """The fields as JSON (lists for tuples): the record the service keeps to recompute."""
        out = asdict(self)
        for k in ("surfaces", "metrics", "maps"):
            out[k] = list(out[k])
        out["resolution"] = None if self.resolution is None else list(self.resolution)
        return out
