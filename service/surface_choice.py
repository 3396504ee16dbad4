"""Which surface a comparison uses when none is named: the one that sees most of the pair.

The paper's surface2 (HFM16, Section 8) sees about half of a typical pair's BRDF difference
(the blind-spot report's ``visible_fraction``) or less.  The waves surfaces, optimised by our
offline stage for each domain (``tables/recipes/waves*.json``), see much more at about the
same cost (one 640x480 image).  Measured by ``bench/bench_default_surface.py`` (the median
visible_fraction over three analytic pairs per domain, and the time of a compare with a
cold test relative to surface2's, 640x480; the cost ratio is noisy on a busy machine):

========================  ==========  ================  ==================  =============
pair's domain             surface     visible_fraction  surface2 sees       cost
========================  ==========  ================  ==================  =============
isotropic (both sides)    waves-iso   0.97              0.55                1.0x to 1.45x
4D (either anisotropic)   waves       0.73              0.38                0.9x to 1.0x
========================  ==========  ================  ==================  =============

The view stacks see more (``waves-iso-stack2`` 0.998, ``waves-stack4`` 0.99) at 2.6 and
3.5 times the cost, over the 2x budget of a default; they stay one argument away
(``surfaces=["waves-stack4"]``), as do the paper's surfaces (``surfaces=["surface2"]``),
which the paper's experiments name.

The rule (:func:`choose_surfaces`): the pair's blind-spot domain
(:func:`brdfdiff.blindspot.pair_domain`) picks :data:`DEFAULT_BY_DOMAIN`; a store that does
not know that table falls back to :data:`PAPER_SURFACE`.  The choice and its reason are
recorded in the result (``reproducibility["surface_choice"]``).
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["DEFAULT_BY_DOMAIN", "PAPER_SURFACE", "choose_surfaces", "named_choice"]

#: The default table for each blind-spot domain (see the module's table for why).
DEFAULT_BY_DOMAIN = {"isotropic": "waves-iso", "4d": "waves"}

#: The paper's surface (HFM16): the fallback, and what its experiments use.
PAPER_SURFACE = "surface2"

_WHY = {
    "isotropic": "both BRDFs are isotropic: waves-iso sees most of the isotropic domain of any "
                 "single image (visible_fraction about 0.97 against 0.55 for the paper's "
                 "surface2, at about the same cost)",
    "4d": "at least one BRDF is anisotropic or not known to be isotropic: waves sees most of "
          "the 4D domain of any single image (visible_fraction about 0.73 against 0.38 for "
          "the paper's surface2, at about the same cost)",
}


def choose_surfaces(domain: str, known: Iterable[str]) -> tuple[tuple[str, ...], dict]:
    """The default surfaces of a pair whose blind-spot domain is ``domain``.

    Parameters
    ----------
    domain : {"isotropic", "4d"}
        The pair's domain (:func:`brdfdiff.blindspot.pair_domain`).
    known : iterable of str
        The table names the store can serve.

    Returns
    -------
    surfaces : tuple of str
        One name.
    record : dict
        ``{"chosen": "default", "surfaces": [...], "domain", "reason"}``, for the result's
        reproducibility record.

    Raises
    ------
    LookupError
        The store knows neither the default nor the paper's surface.
    """
    known = set(known)
    name = DEFAULT_BY_DOMAIN[domain]
    reason = _WHY[domain]
    if name not in known:
        if PAPER_SURFACE not in known:
            raise LookupError(f"no surface named and the store has neither {name} nor "
                              f"{PAPER_SURFACE}: name one (surfaces=[...])")
        reason = f"{name} is not in this table store: the paper's {PAPER_SURFACE} instead"
        name = PAPER_SURFACE
    return (name,), {"chosen": "default", "surfaces": [name], "domain": domain,
                     "reason": reason}


def named_choice(surfaces: Iterable[str]) -> dict:
    """The record of surfaces the caller named."""
    return {"chosen": "named", "surfaces": list(surfaces), "reason": "named by the caller"}
