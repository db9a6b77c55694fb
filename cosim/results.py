"""Result tables: CSV files written atomically through pandas."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pandas as pd


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def replace_atomic(tmp: str | Path, path: Path) -> None:
    """Give a temporary file the usual permissions and move it into place."""
    os.chmod(tmp, _umask_mode())
    os.replace(tmp, path)


def write_csv_atomic(df: pd.DataFrame, path: str | Path, *, float_format: str = "%.17g") -> None:
    """Write df to path so that readers never see a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="") as f:
            df.to_csv(f, index=False, float_format=float_format, na_rep="nan")
        replace_atomic(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
