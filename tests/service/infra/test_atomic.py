"""The one atomic writer: whole files or nothing, ordinary permissions, no temporaries left."""

from __future__ import annotations

import json
import os

import pytest

from brdfdiff.infra.atomic import atomic_path, write_bytes_atomic, write_json_atomic


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@pytest.mark.parametrize("durable", [True, False])
def test_writes_whole_files_with_ordinary_permissions(tmp_path, durable):
    path = tmp_path / "a.bin"
    write_bytes_atomic(path, b"one", durable=durable)
    assert path.read_bytes() == b"one"
    assert path.stat().st_mode & 0o777 == 0o666 & ~_umask()  # not mkstemp's 0600
    write_bytes_atomic(path, b"two", durable=durable)
    assert path.read_bytes() == b"two"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "r.json"
    write_json_atomic(path, {"v": 1})
    with pytest.raises(RuntimeError), atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("disk full")
    assert json.loads(path.read_text()) == {"v": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_strict_json_and_a_missing_directory_are_errors(tmp_path):
    with pytest.raises(ValueError):
        write_json_atomic(tmp_path / "x.json", {"v": float("nan")})
    with pytest.raises(ValueError, match="does not exist"):
        write_json_atomic(tmp_path / "no" / "x.json", {})
    assert not list(tmp_path.iterdir())
