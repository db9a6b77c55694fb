"""A sweep's results folder: rows written as they come, the case table, the manifest.

::

    DIR/parts/part-NNNNNN.parquet   finished case rows, appended in small parts (atomic files):
                                    an interrupted sweep keeps every part written; a rerun
                                    reads the keys and statuses to skip what is done
    DIR/series/KEY.RUN.parquet      --keep-series: each run's time series of a case
    DIR/cases.parquet, cases.csv    the case table of the current sweep file (one row per
                                    finished case, in the file's case order)
    DIR/manifest.json               provenance and status counts

Memory stays bounded: rows are buffered only until the next part is written, time series go
to disk as they arrive, and nothing of a case's tables is kept.
"""

from __future__ import annotations

import json
import os
import subprocess
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import pandas as pd

from cosim.paths import ROOT
from cosim.results import replace_atomic, write_csv_atomic

#: Columns of a case row other than the axes and the metrics, in table order.
HEAD = ("case_id", "study")
STATE = ("status", "reason")
TAIL = ("wall_time_s", "run_wall_s", "fmu_time_s", "fmu_loads", "worker", "key")


def _write_atomic(path: Path, write: Callable[[Path], object]) -> None:
    """``write`` a temporary file beside ``path``, then move it into place: readers (and a
    rerun after an interruption) see the old file or the new one, never a part."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    try:
        write(tmp)
        replace_atomic(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_bytes_atomic(data: bytes, path: Path) -> None:
    _write_atomic(path, lambda tmp: tmp.write_bytes(data))


def write_parquet_atomic(df: pd.DataFrame, path: Path) -> None:
    _write_atomic(path, lambda tmp: df.to_parquet(tmp, index=False))


def write_json_atomic(data: dict[str, Any], path: Path) -> None:
    text = json.dumps(data, indent=2, default=str) + "\n"
    _write_atomic(path, lambda tmp: tmp.write_text(text))


class CaseStore:
    """The results folder of one sweep (see the module doc)."""

    def __init__(self, out: Path, flush_rows: int = 25, flush_seconds: float = 2.0) -> None:
        self.out = Path(out)
        self.parts = self.out / "parts"
        self.series = self.out / "series"
        self.flush_rows = flush_rows
        self.flush_seconds = flush_seconds
        self._buffer: list[dict[str, Any]] = []
        self._last_flush = time.monotonic()

    # ---- parts ------------------------------------------------------------------------------
    def _part_files(self) -> list[Path]:
        return sorted(self.parts.glob("part-*.parquet"))

    def _next_part(self) -> Path:
        files = self._part_files()
        n = int(files[-1].stem.split("-")[1]) + 1 if files else 1
        return self.parts / f"part-{n:06d}.parquet"

    def statuses(self) -> dict[str, str]:
        """key -> status of every stored row (a later part wins)."""
        out: dict[str, str] = {}
        for f in self._part_files():
            df = pd.read_parquet(f, columns=["key", "status"])
            out.update(zip(df["key"], df["status"], strict=True))
        return out

    def add(self, row: dict[str, Any]) -> None:
        """Buffer a finished row; a part is written every few rows or seconds."""
        self._buffer.append(row)
        if (len(self._buffer) >= self.flush_rows
                or time.monotonic() - self._last_flush >= self.flush_seconds):
            self.flush()

    def flush(self) -> None:
        if self._buffer:
            write_parquet_atomic(pd.DataFrame(self._buffer), self._next_part())
            self._buffer = []
        self._last_flush = time.monotonic()

    def write_series(self, key: str, run: str, data: bytes) -> Path:
        path = self.series / f"{key}.{run}.parquet"
        write_bytes_atomic(data, path)
        return path

    def rows(self) -> pd.DataFrame:
        """Every stored row, the latest per key."""
        files = self._part_files()
        if not files:
            return pd.DataFrame(columns=[*HEAD, *STATE, *TAIL])
        df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
        return df.drop_duplicates("key", keep="last").reset_index(drop=True)

    def compact(self) -> None:
        """One part with the latest row per key in place of many."""
        files = self._part_files()
        if len(files) > 1:
            write_parquet_atomic(self.rows(), self._next_part())
            for f in files:
                f.unlink()

    # ---- the case table ---------------------------------------------------------------------
    def table(self, identity: pd.DataFrame) -> pd.DataFrame:
        """The finished cases of ``identity`` (case_id, study, the axes, key: one row per case
        of the sweep file, in order) joined with their stored rows: identity, status and
        reason, the metrics (in the order the rows give them), times, worker, key."""
        rows = self.rows()
        own = [c for c in rows.columns if c in identity.columns and c != "key"]
        df = identity.merge(rows.drop(columns=own), on="key", how="inner", sort=False)
        axes = [c for c in identity.columns if c not in (*HEAD, "key")]
        for c in (*STATE, *TAIL):
            if c not in df.columns:
                df[c] = pd.Series(dtype=float)
        known = {*HEAD, *axes, *STATE, *TAIL}
        metrics = [c for c in df.columns if c not in known]
        return df[[*HEAD, *axes, *STATE, *metrics, *TAIL]]

    def write_table(self, df: pd.DataFrame) -> None:
        write_parquet_atomic(df, self.out / "cases.parquet")
        write_csv_atomic(df, self.out / "cases.csv", float_format="%.10g")


def status_counts(statuses: Iterable[str], total: int) -> dict[str, int]:
    counts: dict[str, int] = {}
    for s in statuses:
        counts[s] = counts.get(s, 0) + 1
    counts["pending"] = total - sum(counts.values())
    counts["total"] = total
    return counts


def git_commit(root: Path = ROOT) -> dict[str, Any] | None:
    """The checkout's commit and whether it has changes, if it is a git checkout."""
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], check=True,
                              capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], check=True, capture_output=True,
                               text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": head, "dirty": bool(dirty)}


def package_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("space-robot-cosim")
    except metadata.PackageNotFoundError:
        import cosim

        return cosim.__version__
