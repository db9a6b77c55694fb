"""Result files: CSV and text files written atomically, and results folders published whole.

An invocation of ``cosim run`` writes its files into a staging folder beside the results folder
(``.<name>.staging-<pid>-<random>``) and publishes it in one step (:meth:`Staging.publish`): the
staging folder and the results folder are exchanged atomically (``renameat2`` with
``RENAME_EXCHANGE``; where the file system lacks it, two renames), so the results folder holds
the files of exactly one invocation at every moment, those its ``manifest.json`` lists. Entries
of the previous folder that no invocation wrote (its manifest does not list them: an animation
made afterwards, a sub-folder of other results) are carried over unchanged. Publishing holds an
exclusive lock (``flock``) on the parent folder, so two invocations never publish into one
folder at the same time; the second waits (at most :data:`LOCK_TIMEOUT` s) and then publishes
its own files whole.
"""

from __future__ import annotations

import csv
import ctypes
import errno
import fcntl
import fnmatch
import io
import json
import os
import shutil
import tempfile
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, TextIO

import numpy as np
import pandas as pd

#: integers at most this large are written the same by "%.12g" and by pandas
_EXACT_INT = 10**12
MANIFEST = "manifest.json"
#: How long a publish waits for another invocation's publish into the same parent folder, s.
LOCK_TIMEOUT = 60.0
#: What ``cosim run`` writes, for a folder written before manifests existed (no manifest.json):
#: such files are replaced; anything else in it is carried over.
OUTPUT_PATTERNS = ("*.csv", "*.columns.json", "*.snapshots.png", "*.tau.png", "*.html",
                   "summary.md", "REPORT.md", "fig2_individual.png", "fig3a_phase1.png",
                   "fig3b_phase2.png", "fig4_torque.png", "energy.png")


class ResultsFolderError(OSError):
    """The results folder cannot be written (the message names the path and why)."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _umask_mode() -> int:
    return 0o666 & ~_umask()


def replace_atomic(tmp: str | Path, path: Path) -> None:
    """Give a temporary file the usual permissions and move it into place."""
    os.chmod(tmp, _umask_mode())
    os.replace(tmp, path)


@contextmanager
def _atomic_file(path: Path, newline: str | None = None) -> Iterator[TextIO]:
    """A text file that appears at ``path`` whole when the block ends, or not at all."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline=newline) as f:
            yield f
        replace_atomic(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _numeric(df: pd.DataFrame, float_format: str) -> np.ndarray | None:
    """The table as floats, if every value is written the same by ``float_format`` (pandas
    writes the float columns with it and the integer columns as integers), else None."""
    kinds = {dt.kind for dt in df.dtypes}
    if not kinds <= {"f", "i", "u"} or not float_format.endswith("g") or not len(df.columns):
        return None
    for name in df.columns[[dt.kind in "iu" for dt in df.dtypes]]:
        col = df[name].to_numpy()
        if len(col) and np.abs(col).max() >= _EXACT_INT:
            return None
    return df.to_numpy(float)


def _write_frame(df: pd.DataFrame, f: IO[str], float_format: str, header: bool) -> None:
    values = _numeric(df, float_format)
    if values is None:
        df.to_csv(f, index=False, header=header, float_format=float_format, na_rep="nan")
        return
    if header:
        text = io.StringIO()
        csv.writer(text, lineterminator="\n").writerow([str(c) for c in df.columns])
        f.write(text.getvalue())
    row = ",".join([float_format] * values.shape[1]) + "\n"
    for chunk in range(0, len(values), 4096):  # keep the text of one chunk in memory at a time
        f.write("".join([row % tuple(r) for r in values[chunk:chunk + 4096].tolist()]))


def write_csv(df: pd.DataFrame, f: IO[str], *, float_format: str = "%.17g") -> None:
    """``df.to_csv(f, index=False, float_format=float_format, na_rep="nan")``, the same text;
    a numeric table is formatted row by row with one format string (several times faster)."""
    write_csv_chunks([df], f, float_format=float_format)


def write_csv_chunks(chunks: Iterable[pd.DataFrame], f: IO[str], *,
                     float_format: str = "%.17g") -> None:
    """:func:`write_csv` of the chunks one after the other (the same text as of the table they
    make up), one chunk in memory at a time; the header is the first chunk's."""
    for k, df in enumerate(chunks):
        _write_frame(df, f, float_format, header=k == 0)


def write_csv_atomic(df: pd.DataFrame, path: str | Path, *, float_format: str = "%.17g") -> None:
    """Write df to path so that readers never see a half-written file."""
    write_csv_chunks_atomic([df], path, float_format=float_format)


def write_csv_chunks_atomic(chunks: Iterable[pd.DataFrame], path: str | Path, *,
                            float_format: str = "%.17g") -> None:
    """:func:`write_csv_chunks` to path so that readers never see a half-written file."""
    with _atomic_file(Path(path), newline="") as f:
        write_csv_chunks(chunks, f, float_format=float_format)


def write_text_atomic(text: str, path: Path) -> None:
    with _atomic_file(path) as f:
        f.write(text)


# ---- the results folder ------------------------------------------------------------------------

def check_folder(target: str | Path) -> Path:
    """The results folder as an absolute path, checked before anything runs: it and every
    existing parent must be folders, and the parent it is published in writable (a probe folder
    is made and removed there, and inside the folder if it exists). Raises
    :class:`ResultsFolderError`."""
    target = Path(target).absolute()
    for p in (target, *target.parents):
        if p.exists() and not p.is_dir():
            what = "is" if p == target else f"is under {p}, which is"
            raise ResultsFolderError(f"results folder {target} {what} a file, not a folder")
    if target.exists() and os.path.ismount(target):
        raise ResultsFolderError(f"results folder {target} is a mount point: give a folder "
                                 "inside it (a results folder is replaced as a whole)")
    existing = next(p for p in (target.parent, *target.parents) if p.exists())
    for folder in (existing, target) if target.exists() else (existing,):
        try:
            os.rmdir(tempfile.mkdtemp(prefix=".cosim-probe-", dir=folder))
        except OSError as e:
            raise ResultsFolderError(f"results folder {target}: cannot write in {folder} "
                                     f"({e.strerror or e})") from None
    return target


def _staging_prefix(target: Path) -> str:
    return f".{target.name}.staging-"


def _listed_files(target: Path) -> set[str] | None:
    """The entries the folder's manifest lists (and the manifest); None without a manifest."""
    try:
        files = json.loads((target / MANIFEST).read_text())["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return {*files, MANIFEST}


def _carried_over(target: Path) -> list[str]:
    """The entries of the current folder that no invocation wrote (see the module's doc)."""
    if not target.is_dir():
        return []
    listed = _listed_files(target)
    out = []
    for entry in sorted(os.listdir(target)):
        if listed is not None:
            written = entry in listed
        else:
            written = any(fnmatch.fnmatch(entry, pat) for pat in (*OUTPUT_PATTERNS, MANIFEST))
        if not written:
            out.append(entry)
    return out


_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2); False where that is not available."""
    fn = getattr(ctypes.CDLL(None, use_errno=True), "renameat2", None)
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


@contextmanager
def _locked(folder: Path, timeout: float) -> Iterator[None]:
    """An exclusive flock on a folder, waited for at most ``timeout`` s."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise ResultsFolderError(
                        f"another invocation has been publishing into {folder} for "
                        f"{timeout:g} s (lock held); try again") from None
                time.sleep(0.05)
        yield
    finally:
        os.close(fd)


def _remove_stale(target: Path) -> None:
    """Staging folders of processes that no longer exist (killed before they finished)."""
    prefix = _staging_prefix(target)
    for p in target.parent.glob(prefix + "*"):
        pid = p.name[len(prefix):].split("-", 1)[0]
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            shutil.rmtree(p, ignore_errors=True)
        except (ValueError, PermissionError):
            pass


class Staging:
    """A staging folder beside ``target``: write the invocation's files into :attr:`path`,
    then :meth:`publish` it (or :meth:`discard` it; leaving the ``with`` block does)."""

    def __init__(self, target: Path) -> None:
        self.target = target
        target.parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f"{_staging_prefix(target)}{os.getpid()}-",
                                          dir=target.parent))
        # the mode of the folder it replaces, else the usual one (mkdtemp makes it 0700)
        mode = target.stat().st_mode & 0o7777 if target.is_dir() else 0o777 & ~_umask()
        os.chmod(self.path, mode)

    def files(self) -> list[str]:
        return sorted(os.listdir(self.path))

    def publish(self, timeout: float = LOCK_TIMEOUT) -> None:
        """Make the staging folder the results folder in one step (module doc)."""
        with _locked(self.target.parent, timeout):
            _remove_stale(self.target)
            moved: list[str] = []
            try:
                for entry in _carried_over(self.target):
                    if not (self.path / entry).exists():
                        os.rename(self.target / entry, self.path / entry)
                        moved.append(entry)
                self._swap()
            except BaseException:
                for entry in moved:  # put back what was carried over
                    os.rename(self.path / entry, self.target / entry)
                raise
        self.discard()

    def _swap(self) -> None:
        """Exchange staging and target; afterwards :attr:`path` holds the old folder."""
        if not self.target.exists():
            os.rename(self.path, self.target)
            return
        if _exchange(self.path, self.target):
            return
        old = Path(tempfile.mkdtemp(prefix=f"{_staging_prefix(self.target)}{os.getpid()}-",
                                    dir=self.target.parent))
        os.rename(self.target, old / "old")
        try:
            os.rename(self.path, self.target)
        except BaseException:
            os.rename(old / "old", self.target)
            os.rmdir(old)
            raise
        self.path = old

    def discard(self) -> None:
        shutil.rmtree(self.path, ignore_errors=True)

    def __enter__(self) -> Staging:
        return self

    def __exit__(self, *exc: object) -> None:
        self.discard()
