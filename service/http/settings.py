"""Settings of the HTTP service, in one typed place, read from ``BRDFDIFF_*`` variables.

=================================  ==============================================  ===========
Variable                           Meaning                                         Default
=================================  ==============================================  ===========
``BRDFDIFF_TABLES``                directory of the direction tables               ``tables/``
``BRDFDIFF_TOKEN``                 bearer token required by POST endpoints         none (open)
``BRDFDIFF_CORS_ORIGINS``          comma-separated allowed CORS origins            none (off)
``BRDFDIFF_MAX_UPLOAD_MB``         cap of each uploaded BRDF file (MiB), after     64
                                   gzip decompression (a MERL file is 33.4 MiB)
``BRDFDIFF_MAX_BODY_MB``           cap of a whole request body as sent (MiB)       160
``BRDFDIFF_WORKERS``               threads doing CPU work, per process             cores / P
``BRDFDIFF_MAX_QUEUE``             requests waiting for a worker before 503        32
``BRDFDIFF_RESULTS``               results kept in memory per process              64
``BRDFDIFF_RESULT_TTL_S``          seconds a result (and its map URLs) is kept     900
``BRDFDIFF_RESULT_IMAGES``         of those, the newest that keep their images in  8
                                   memory (older: recomputed on first download)
``BRDFDIFF_DEFAULT_RESOLUTION``    table size when a request names none (WxH)      recipe size
``BRDFDIFF_REFERENCE_CACHE_MB``    memory for reused reference renders (MiB),      256
                                   0 off
``BRDFDIFF_DATA_DIR``              directory shared by every process: uploaded     private
                                   BRDFs (``brdfs/``) and results (``results/``)   temp dir
``BRDFDIFF_BRDF_MEMORY_MB``        parsed uploaded BRDFs kept in memory (MiB, LRU  512
                                   per process)
``BRDFDIFF_BRDF_DISK_MB``          uploaded BRDF files kept in ``DATA_DIR/brdfs``  4096
                                   (MiB, least recently used evicted)
``BRDFDIFF_MAX_BATCH``             most tests in one POST /v1/compare/batch        100
``BRDFDIFF_PROCESSES``             server processes on one port (P;                1
                                   ``brdfdiff serve --processes``)
=================================  ==============================================  ===========

With no ``BRDFDIFF_DATA_DIR`` a single process uses a private temporary directory, removed at
shutdown; ``brdfdiff serve --processes N`` creates one that all N processes share.  Several
replicas behind a reverse proxy must be given the same ``BRDFDIFF_DATA_DIR`` (a shared file
system), see ``docs/service.md``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from brdfdiff.errors import InvalidInput
from brdfdiff.infra.executors import default_workers
from brdfdiff.validation import parse_resolution

__all__ = ["Settings", "RESOLUTIONS"]

#: Table sizes (W, H) a request may ask for.
RESOLUTIONS: tuple[tuple[int, int], ...] = ((160, 120), (320, 240), (640, 480), (1280, 960))


@dataclass(frozen=True)
class Settings:
    """Configuration of :func:`brdfdiff.http.create_app`.

    Attributes
    ----------
    tables : pathlib.Path or None
        Table directory (None: ``BRDFDIFF_TABLES`` or the repository's ``tables/``).
    token : str or None
        When set, every POST endpoint requires ``Authorization: Bearer <token>`` (else 401).
    cors_origins : tuple of str
        Allowed CORS origins; empty disables CORS.
    max_upload_bytes : int
        Largest uploaded BRDF file in bytes, counted after gzip decompression (a ``.gz`` file
        part, or ``Content-Encoding: gzip``); a larger file gets 413 as soon as the limit is
        crossed, so a gzip bomb is never expanded further.  The default (64 MiB) admits a MERL
        file (34,992,012 bytes) on each side of a comparison.
    max_body_bytes : int
        Largest request body in bytes as sent on the wire (413 as soon as it is crossed);
        the default (160 MiB) holds two MERL files with room for the form.
    max_json_bytes : int
        Largest JSON body or JSON form part.
    workers : int
        Threads for CPU work (shading, metrics, encoding, file parsing).
    max_queue : int
        Jobs allowed to wait for a worker; beyond ``workers + max_queue`` jobs in flight a
        request gets 503 with ``Retry-After``.
    result_capacity : int
        Results kept in memory for the map and render downloads (oldest evicted first).
    result_ttl_s : float
        Seconds a result stays downloadable.
    result_images : int
        Of the kept results, how many of the newest keep their images in memory (default 8);
        an older one's images are recomputed from its recipe on first download (one compare's
        time), so a client reading numbers only holds no image memory beyond these.
    result_max_bytes : int
        Memory budget of the kept results (oldest evicted first).
    resolutions : tuple of (int, int)
        Table sizes a request may ask for.
    default_resolution : (int, int) or None
        Table size used when a request names none (None: each recipe's size, 640x480).
    build_missing : bool
        Build a missing table on first use (else 404).
    data_dir : pathlib.Path or None
        Storage shared by every process of the service: ``brdfs/`` (uploaded BRDF files,
        content-addressed) and ``results/`` (result documents, recipes and encoded images).
        None: a private temporary directory created by the app and removed at shutdown.
    brdf_memory_bytes : int
        Memory budget (bytes) of the parsed uploaded BRDFs kept per process (LRU); an evicted
        one is parsed again from ``data_dir``.
    brdf_disk_bytes : int
        Disk budget (bytes) of ``data_dir/brdfs``; least recently used files are removed
        beyond it, and their ids answer 404 ("upload it again").
    max_batch : int
        Most tests in one ``POST /v1/compare/batch``.
    processes : int
        Server processes sharing the port (``brdfdiff serve --processes``); numba threads per
        process are the cores divided by it.
    reference_cache_bytes : int
        Memory budget of the reference cache (:mod:`brdfdiff.reference_cache`): the render and
        display images of a reference are reused when the same reference BRDF is compared on
        the same table again; 0 disables it.  Results are identical either way.
    """

    tables: Path | None = None
    token: str | None = None
    cors_origins: tuple[str, ...] = ()
    max_upload_bytes: int = 64 * 1024 * 1024
    max_body_bytes: int = 160 * 1024 * 1024
    max_json_bytes: int = 1024 * 1024
    workers: int = field(default_factory=default_workers)
    max_queue: int = 32
    result_capacity: int = 64
    result_ttl_s: float = 900.0
    result_images: int = 8
    result_max_bytes: int = 1024 * 1024 * 1024
    resolutions: tuple[tuple[int, int], ...] = RESOLUTIONS
    default_resolution: tuple[int, int] | None = None
    build_missing: bool = True
    reference_cache_bytes: int = 256 * 1024 * 1024
    data_dir: Path | None = None
    brdf_memory_bytes: int = 512 * 1024 * 1024
    brdf_disk_bytes: int = 4096 * 1024 * 1024
    max_batch: int = 100
    processes: int = 1

    def __post_init__(self):
        if self.workers < 1 or self.max_queue < 0:
            raise InvalidInput("workers must be >= 1 and max_queue >= 0")
        if self.max_upload_bytes < 1 or self.result_capacity < 1 or self.max_body_bytes < 1:
            raise InvalidInput("max_upload_bytes, max_body_bytes and result_capacity must be "
                             "positive")
        if self.max_batch < 1 or self.processes < 1:
            raise InvalidInput("max_batch and processes must be >= 1")
        if self.result_images < 0:
            raise InvalidInput("result_images (BRDFDIFF_RESULT_IMAGES) must be >= 0")
        if self.brdf_memory_bytes < 0 or self.brdf_disk_bytes < 0:
            raise InvalidInput("brdf_memory_bytes and brdf_disk_bytes must be >= 0")
        if self.reference_cache_bytes < 0:
            raise InvalidInput("reference_cache_bytes must be >= 0")
        if self.default_resolution is not None and \
                tuple(self.default_resolution) not in self.resolutions:
            raise InvalidInput(f"default resolution {self.default_resolution} is not one of the "
                             "allowed resolutions")

    @classmethod
    def from_env(cls, environ=None, **overrides) -> Settings:
        """Settings from ``BRDFDIFF_*`` environment variables, then ``overrides``.

        Parameters
        ----------
        environ : mapping, optional
            Variables to read (default :data:`os.environ`).
        **overrides
            Field values that win over the environment (``None`` values are ignored).

        Raises
        ------
        ValueError
            A variable that does not parse (the message names it).
        """
        env = os.environ if environ is None else environ
        values: dict = {}

        def number(var, conv, key, scale=1):
            raw = env.get(var)
            if raw is None or raw.strip() == "":
                return
            try:
                values[key] = conv(float(raw) * scale) if conv is int else conv(raw)
            except (ValueError, OverflowError):  # not a number, or inf for an int setting
                raise InvalidInput(f"{var}: expected a number, got {raw!r}") from None

        if env.get("BRDFDIFF_TABLES"):
            values["tables"] = Path(env["BRDFDIFF_TABLES"])
        if env.get("BRDFDIFF_TOKEN"):
            values["token"] = env["BRDFDIFF_TOKEN"]
        if env.get("BRDFDIFF_CORS_ORIGINS"):
            values["cors_origins"] = tuple(
                o.strip() for o in env["BRDFDIFF_CORS_ORIGINS"].split(",") if o.strip())
        number("BRDFDIFF_MAX_UPLOAD_MB", int, "max_upload_bytes", 1024 * 1024)
        number("BRDFDIFF_MAX_BODY_MB", int, "max_body_bytes", 1024 * 1024)
        number("BRDFDIFF_WORKERS", int, "workers")
        number("BRDFDIFF_BRDF_MEMORY_MB", int, "brdf_memory_bytes", 1024 * 1024)
        number("BRDFDIFF_BRDF_DISK_MB", int, "brdf_disk_bytes", 1024 * 1024)
        number("BRDFDIFF_MAX_BATCH", int, "max_batch")
        number("BRDFDIFF_PROCESSES", int, "processes")
        if env.get("BRDFDIFF_DATA_DIR"):
            values["data_dir"] = Path(env["BRDFDIFF_DATA_DIR"])
        number("BRDFDIFF_MAX_QUEUE", int, "max_queue")
        number("BRDFDIFF_RESULTS", int, "result_capacity")
        number("BRDFDIFF_RESULT_TTL_S", float, "result_ttl_s")
        number("BRDFDIFF_RESULT_IMAGES", int, "result_images")
        number("BRDFDIFF_REFERENCE_CACHE_MB", int, "reference_cache_bytes", 1024 * 1024)
        if env.get("BRDFDIFF_DEFAULT_RESOLUTION"):
            try:
                values["default_resolution"] = parse_resolution(
                    env["BRDFDIFF_DEFAULT_RESOLUTION"], "BRDFDIFF_DEFAULT_RESOLUTION")
            except ValueError as exc:
                raise InvalidInput(str(exc)) from None
        names = {f.name for f in fields(cls)}
        for key, value in overrides.items():
            if key not in names:
                raise TypeError(f"unknown setting {key!r}")
            if value is not None:
                values[key] = value
        if "workers" not in values:  # the cores are shared by the processes
            values["workers"] = max(1, default_workers() // max(1, int(values.get("processes", 1))))
        return cls(**values)

    def with_(self, **changes) -> Settings:
        """A copy with some fields changed."""
        return replace(self, **changes)
