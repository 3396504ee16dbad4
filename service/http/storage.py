"""Storage every process of the service shares: uploaded BRDFs and kept results, on disk.

Layout of the data directory (``BRDFDIFF_DATA_DIR``; a private temporary one by default)::

    brdfs/<hex>.bin          an uploaded BRDF file, decompressed, named by its SHA-256
    brdfs/<hex>.json         its description: id, format, file name, size_bytes, stored_at
    results/<rid>.json       a result: its document, the recipe that recomputes its images,
                             and its creation time (Unix seconds)
    results/<rid>/<surface>/<image>   encoded images (PNG / EXR), written on first download

Every file is written under a temporary name and renamed into place, so a reader in another
process sees a whole file or none.  Uploaded files are also flushed to disk (``fsync``); result
records are not (they live for ``BRDFDIFF_RESULT_TTL_S`` only, and the flush costs about 1 ms
per request).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import time
from pathlib import Path

import numpy as np

from brdfdiff.brdf import load_brdf_bytes
from brdfdiff.errors import InvalidInput
from brdfdiff.infra.atomic import write_bytes_atomic
from brdfdiff.lru import ByteLRU

__all__ = ["BRDF_ID", "BrdfStore", "ResultDisk", "parse_brdf_id", "evicted_message"]

#: An uploaded BRDF's id: ``sha256:`` and the 64 hex digits of the decompressed file.
BRDF_ID = re.compile(r"^sha256:([0-9a-f]{64})$")


def parse_brdf_id(value) -> str | None:
    """The hex digest of a BRDF id, or None when ``value`` is not one."""
    m = BRDF_ID.match(value) if isinstance(value, str) else None
    return m.group(1) if m else None


def evicted_message(brdf_id: str) -> str:
    return (f"{brdf_id}: not on this server (never uploaded, or evicted from the BRDF store); "
            "upload it again with POST /v1/brdfs")


def _write_small(path: Path, data: bytes) -> None:
    """Write a rebuildable record atomically, without fsync
    (:func:`brdfdiff.infra.atomic.write_bytes_atomic` with ``durable=False``)."""
    write_bytes_atomic(path, data, durable=False)


def _nbytes(brdf) -> int:
    """Memory held by a parsed BRDF: its numpy arrays (at least 1 byte)."""
    total = sum(v.nbytes for v in vars(brdf).values() if isinstance(v, np.ndarray))
    return max(1, int(total))


class BrdfStore:
    """Uploaded measured BRDFs, content-addressed: an LRU of parsed BRDFs in memory in front
    of their files in ``directory``.

    Parameters
    ----------
    directory : path
        ``DATA_DIR/brdfs``, shared by every process.
    memory_bytes : int
        Budget of the parsed BRDFs kept in this process (LRU, bytes of their arrays).
    disk_bytes : int
        Budget of the files in ``directory``; the least recently used are removed beyond it
        (an access refreshes a file's modification time).
    """

    def __init__(self, directory, memory_bytes: int, disk_bytes: int):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.memory_bytes = int(memory_bytes)
        self.disk_bytes = int(disk_bytes)
        self._memory = ByteLRU(self.memory_bytes)  # parsed BRDFs by hex digest

    def _paths(self, hexdigest: str) -> tuple[Path, Path]:
        return self.directory / f"{hexdigest}.bin", self.directory / f"{hexdigest}.json"

    # ------------------------------------------------------------------ memory
    def _remember(self, hexdigest: str, brdf) -> None:
        self._memory.put(hexdigest, brdf, _nbytes(brdf))

    def _forget(self, hexdigest: str) -> None:
        self._memory.pop(hexdigest)

    # ------------------------------------------------------------------ public
    def put(self, data: bytes, filename: str):
        """Parse ``data`` and keep it; returns ``(description, brdf, created)``.

        Runs on a worker thread (parsing and hashing a MERL file take about 0.1 s).

        Raises
        ------
        brdfdiff.brdf.BRDFError
            Unrecognised or invalid file (the message names it).
        ValueError
            When the file alone is over the disk budget.
        """
        import hashlib

        hexdigest = hashlib.sha256(data).hexdigest()
        brdf = self.cached(hexdigest)
        if brdf is not None and brdf.filename == os.path.basename(str(filename)):
            self._touch(hexdigest)
            return self.describe(hexdigest) or {}, brdf, False
        brdf = load_brdf_bytes(data, filename)
        data_path, meta_path = self._paths(hexdigest)
        created = not (data_path.is_file() and meta_path.is_file())
        if created:
            if len(data) > self.disk_bytes:
                raise InvalidInput(f"{filename}: {len(data)} bytes is over the BRDF store's "
                                 f"disk budget of {self.disk_bytes} bytes "
                                 "(BRDFDIFF_BRDF_DISK_MB)")
            desc = {"id": f"sha256:{hexdigest}", "format": brdf.format,
                    "filename": brdf.filename, "size_bytes": len(data),
                    "stored_at": round(time.time(), 3)}
            write_bytes_atomic(data_path, data)
            write_bytes_atomic(meta_path, json.dumps(desc).encode())
            self._trim_disk(keep=hexdigest)
        else:
            self._touch(hexdigest)
        self._remember(hexdigest, brdf)
        return self.describe(hexdigest) or {}, brdf, created

    def describe(self, hexdigest: str) -> dict | None:
        """The stored description of ``hexdigest``, or None when the server lacks it."""
        data_path, meta_path = self._paths(hexdigest)
        try:
            desc = json.loads(meta_path.read_text())
        except (OSError, ValueError):
            return None
        return desc if data_path.is_file() else None

    def has(self, hexdigest: str) -> bool:
        """Whether the shared directory holds ``hexdigest`` (what every process answers)."""
        return self.describe(hexdigest) is not None

    def cached(self, hexdigest: str):
        """The parsed BRDF from this process's memory when its file is still stored, else
        None (cheap: no parsing)."""
        brdf = self._memory.get(hexdigest)
        if brdf is None:
            return None
        if not self._paths(hexdigest)[0].is_file():  # evicted by another process
            self._forget(hexdigest)
            return None
        return brdf

    def get(self, hexdigest: str):
        """The parsed BRDF ``hexdigest`` (from memory, else parsed from its file), or None."""
        brdf = self.cached(hexdigest)
        if brdf is not None:
            return brdf
        desc = self.describe(hexdigest)
        if desc is None:
            return None

        try:
            data = self._paths(hexdigest)[0].read_bytes()
        except OSError:  # evicted by another process meanwhile
            return None
        brdf = load_brdf_bytes(data, desc.get("filename") or f"{hexdigest}.bin")
        self._touch(hexdigest)
        self._remember(hexdigest, brdf)
        return brdf

    def _touch(self, hexdigest: str) -> None:
        for p in self._paths(hexdigest):
            try:
                os.utime(p)
            except OSError:
                pass

    def _trim_disk(self, keep: str) -> None:
        """Remove the least recently used files until ``directory`` fits the disk budget."""
        entries = []
        for p in self.directory.glob("*.bin"):
            try:
                st = p.stat()
            except OSError:
                continue
            entries.append((st.st_mtime, st.st_size, p.stem))
        total = sum(e[1] for e in entries)
        for _, size, stem in sorted(entries):
            if total <= self.disk_bytes:
                break
            if stem == keep:
                continue
            for p in self._paths(stem):
                p.unlink(missing_ok=True)
            self._forget(stem)
            total -= size


class ResultDisk:
    """Result records and encoded images in ``directory`` (``DATA_DIR/results``).

    Parameters
    ----------
    directory : path
    ttl_s : float
        Records older than this (by their creation time) are not returned and are swept.
    """

    SWEEP_EVERY_S = 10.0

    def __init__(self, directory, ttl_s: float):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.ttl_s = float(ttl_s)
        self._last_sweep = 0.0

    def _record(self, rid: str) -> Path:
        return self.directory / f"{rid}.json"

    def put(self, rid: str, document: dict, recipe: dict, created: float) -> None:
        """Write the record of result ``rid`` (document, recipe, Unix creation time)."""
        body = json.dumps({"document": document, "recipe": recipe, "created": created},
                          separators=(",", ":")).encode()
        _write_small(self._record(rid), body)
        now = time.monotonic()
        if now - self._last_sweep > self.SWEEP_EVERY_S:
            self._last_sweep = now
            self.sweep()

    def get(self, rid: str) -> dict | None:
        """``{"document", "recipe", "created"}`` of ``rid``, or None (unknown or expired)."""
        try:
            record = json.loads(self._record(rid).read_bytes())
        except (OSError, ValueError):
            return None
        if time.time() - float(record.get("created", 0)) > self.ttl_s:
            return None
        return record

    def image_path(self, rid: str, surface: str, image: str) -> Path:
        return self.directory / rid / surface / image

    def get_image(self, rid: str, surface: str, image: str) -> bytes | None:
        try:
            return self.image_path(rid, surface, image).read_bytes()
        except OSError:
            return None

    def put_image(self, rid: str, surface: str, image: str, data: bytes) -> None:
        path = self.image_path(rid, surface, image)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            _write_small(path, data)
        except OSError:  # swept meanwhile: the image is still answered, just not kept
            pass

    def sweep(self) -> None:
        """Remove the records (and their images) older than the TTL."""
        limit = time.time() - self.ttl_s
        for p in self.directory.glob("*.json"):
            try:
                if p.stat().st_mtime >= limit:
                    continue
                p.unlink(missing_ok=True)
            except OSError:
                continue
            shutil.rmtree(self.directory / p.stem, ignore_errors=True)
