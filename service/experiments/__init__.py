"""Experiments reproducing parts of Havran, Filip & Myszkowski 2016 (see :mod:`.sensitivity`)."""
