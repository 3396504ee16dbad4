"""The infrastructure floor: what every other part of brdfdiff stands on and nothing of
brdfdiff's own.

``atomic`` (atomic file writes), ``fastmath`` (polynomial sincos/atan2 for kernels),
``executors`` (serial, process and Dask executors; the CPU count), ``userdirs`` (the user
cache), ``allocator`` (glibc heap thresholds, opt-in), ``kernel_cache`` (the :func:`kernel`
decorator: brdfdiff's numba kernels with the prebuilt and the user cache), ``files`` (reading
and writing files with errors that name the path).  Import the modules themselves; this
package re-exports nothing.
"""
