"""fmpy's validation of an FMU file, once per file content.

A file is validated once per process, and a file that validates is remembered across processes
by a marker in the cache folder (``$COSIM_CACHE_DIR``, default ``build/cache/validated``) named
by the SHA-256 of its bytes and fmpy's version: a rebuilt or edited FMU, or another fmpy, is
validated again, so the cache is never stale. A file with problems is never remembered (each run
reports them afresh)."""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from cosim.paths import ROOT

#: this process's results: cache key -> problems
_SEEN: dict[str, list[str]] = {}


def cache_dir() -> Path:
    """Where the markers of validated FMU files are."""
    return Path(os.environ.get("COSIM_CACHE_DIR", ROOT / "build" / "cache" / "validated"))


def file_sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes (hex): what identifies an FMU's content here."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _key(path: Path, sha256: str | None) -> str:
    import fmpy

    return f"{sha256 or file_sha256(path)}-fmpy{fmpy.__version__}"


def _remember(marker: Path, path: Path) -> None:
    """Write the marker atomically; a cache folder that cannot be written is no error."""
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{marker.name}.", dir=marker.parent)
        with os.fdopen(fd, "w") as f:
            f.write(f"{path}\n")
        os.replace(tmp, marker)
    except OSError:
        pass


def validate_fmu(path: str | Path, sha256: str | None = None) -> list[str]:
    """fmpy's ``validate_fmu(path)`` (the problems found, [] if none), once per content.
    ``sha256``: the file's :func:`file_sha256` if the caller has it already."""
    path = Path(path)
    key = _key(path, sha256)
    if key not in _SEEN:
        marker = cache_dir() / f"{key}.ok"
        if marker.exists():
            _SEEN[key] = []
        else:
            from fmpy import validation

            _SEEN[key] = list(validation.validate_fmu(str(path)))
            if not _SEEN[key]:
                _remember(marker, path)
    return list(_SEEN[key])
