"""What a search reads and writes as JSON: its checkpoint (the complete run state, read back
on a resume) and its documents (recipes, logs), written atomically."""

from __future__ import annotations

import json
from pathlib import Path

from brdfdiff.errors import InvalidInput

__all__ = ["CHECKPOINT_VERSION", "read_checkpoint"]

#: Version of the checkpoint document of both searches.
CHECKPOINT_VERSION = 1


def read_checkpoint(path: Path | None) -> dict | None:
    """The state in checkpoint ``path`` (None when there is none), for a resume; removes the
    temporary file a run killed while writing leaves (the checkpoint itself is whole: atomic
    rename).  ``ValueError`` naming the file when it is not valid JSON."""
    if path is None or not path.is_file():
        return None
    try:
        state = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"{path}: checkpoint is not valid JSON ({exc.msg})") from None
    for stale in path.parent.glob(f".{path.name}.*.tmp"):
        stale.unlink(missing_ok=True)
    return state
