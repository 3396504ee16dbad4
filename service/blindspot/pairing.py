"""Which domain a BRDF pair's blind spot is measured on: the isotropy decision.

An isotropic BRDF depends on (theta_i, theta_o, |phi_i - phi_o|) only, so a pair of isotropic
BRDFs is compared on the 1,183 cells of the isotropic domain, any other pair on the 13^4 onion
cells of the whole 4D domain (:mod:`brdfdiff.blindspot.domain`).  :func:`pair_domain` reads
each side's ``isotropic`` flag and records how the domain was chosen.
"""

from __future__ import annotations

from brdfdiff.validation import check_choice

from .domain import DOMAINS

__all__ = ["DOMAIN_CHOICES", "pair_domain", "pair_domain_trusted"]

#: What a caller may ask for: ``"auto"`` (the default) takes the isotropic domain when both
#: BRDFs are isotropic (:attr:`brdfdiff.brdf.BRDF.isotropic` is True) and the 4D one otherwise.
DOMAIN_CHOICES = ("auto",) + DOMAINS


def _isotropy_of(brdf) -> dict:
    """One side's record for :func:`pair_domain`: ``{"name", "isotropic", "basis"}`` (and
    ``"rotation_test"`` when the BRDF carries one)."""
    iso = getattr(brdf, "isotropic", None)
    record = {"name": getattr(brdf, "name", type(brdf).__name__),
              "isotropic": None if iso is None else bool(iso),
              "basis": str(getattr(brdf, "isotropy_basis", "unknown"))}
    test = getattr(brdf, "isotropy_test", None)  # a user BRDF's rotation test: change, close
    if isinstance(test, dict):
        record["rotation_test"] = test
    return record


def pair_domain(reference, test, requested: str = "auto") -> tuple[str, dict]:
    """The domain of a pair's blind-spot report, and the record of how it was decided.

    Parameters
    ----------
    reference, test : BRDF or object
        Their ``isotropic`` (True, False or None) and ``isotropy_basis`` attributes are read;
        an object without them counts as unknown (None).
    requested : {"auto", "4d", "isotropic"}
        ``"auto"``: the isotropic domain when both are isotropic, else 4D.  ``"4d"`` and
        ``"isotropic"`` are taken as asked (the isotropic domain evaluates each BRDF at
        phi_i = 0 only, which for an anisotropic BRDF is one slice of it).

    Returns
    -------
    domain : {"4d", "isotropic"}
    record : dict
        ``{"requested", "domain", "pair_isotropic", "reference": {"name", "isotropic",
        "basis"}, "test": {...}}``; ``pair_isotropic`` is True when both sides are isotropic,
        False when one is not, None when neither is known to be anisotropic and one is unknown.
        A side decided by a rotation test (a user BRDF's ``isotropy_test``) also carries it as
        ``"rotation_test"``: ``{"change", "tolerance", "close", ...}``, ``close`` True (with a
        ``note``) when the change is within a factor of 3 of the tolerance.
    """
    return pair_domain_trusted(reference, test,
                               check_choice("blind_spot_domain", requested, DOMAIN_CHOICES))


def pair_domain_trusted(reference, test, requested: str) -> tuple[str, dict]:
    """:func:`pair_domain` of a ``requested`` domain already checked (a
    :class:`brdfdiff.request.CompareRequest`'s ``blind_spot_domain``, as the engine passes
    it): nothing is checked again."""
    sides = {"reference": _isotropy_of(reference), "test": _isotropy_of(test)}
    flags = [v["isotropic"] for v in sides.values()]
    pair = False if False in flags else (None if None in flags else True)
    domain = requested if requested != "auto" else ("isotropic" if pair else "4d")
    return domain, {"requested": requested, "domain": domain, "pair_isotropic": pair, **sides}

