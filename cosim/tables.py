"""Where a run's result table lives: in memory while it fits in the memory limit, else in a
file that the array maps (``numpy.memmap``), so that the memory a run takes stays bounded
however long it is. Either way the FMUs write its rows through the same addresses, so the
numbers are the same bits; the rows are read back in chunks of :data:`CHUNK_ROWS`
(:func:`row_chunks`) by the CSV writer, the decimation and the summary.

The limit (:func:`memory_limit`) is ``COSIM_TABLE_MEMORY_LIMIT`` if it is set (bytes, or with a
unit: ``512kB``, ``1MB``, ``2.5GiB``), else :data:`MEMORY_FRACTION` of the memory available. An
invocation keeps every run's table until its files are written, so its tables share the limit:
:func:`plan` keeps them in memory in order while they fit, the others on disk, in a folder on
the results folder's file system. A table's file is made there, its blocks reserved
(``posix_fallocate``: a full disk is an error at the start, not a crash in the middle) and
mapped, and removed from the folder at once: nothing is left behind, whatever ends the process,
and the space is freed when the table is.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import sys
import tempfile
import threading
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Without COSIM_TABLE_MEMORY_LIMIT, an invocation's tables take at most this fraction of the
#: memory available in memory.
MEMORY_FRACTION = 0.5
#: The variable that sets the limit (bytes kept in memory by an invocation's tables).
LIMIT_VARIABLE = "COSIM_TABLE_MEMORY_LIMIT"
#: Rows per chunk when a table is read back.
CHUNK_ROWS = 8192
_UNITS = {"": 1, "b": 1, "kb": 10**3, "mb": 10**6, "gb": 10**9, "tb": 10**12,
          "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40}


class TableSpaceError(OSError):
    """A table that does not fit on disk either (the message names the folder and the bytes)."""


def parse_bytes(text: str) -> int:
    """``"1MB"`` -> 1000000, ``"2GiB"`` -> 2147483648, ``"4096"`` -> 4096."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]*)\s*", text)
    if m is None or m.group(2).lower() not in _UNITS:
        raise ValueError(f"{LIMIT_VARIABLE}={text!r}: give a number of bytes, optionally with "
                         "a unit (kB, MB, GB, KiB, MiB, GiB)")
    return int(float(m.group(1)) * _UNITS[m.group(2).lower()])


def available_memory() -> int:
    """Bytes of memory available to a new allocation (MemAvailable, else the free pages)."""
    with contextlib.suppress(OSError, ValueError, StopIteration):
        with open("/proc/meminfo") as f:
            line = next(ln for ln in f if ln.startswith("MemAvailable:"))
        return int(line.split()[1]) * 1024
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def memory_limit() -> int:
    """Bytes an invocation's tables may take in memory (module doc)."""
    text = os.environ.get(LIMIT_VARIABLE, "").strip()
    return parse_bytes(text) if text else int(MEMORY_FRACTION * available_memory())


def gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def nearest_folder(path: Path) -> Path:
    """``path`` or, if it does not exist yet, its nearest existing parent."""
    return next(p for p in (path, *path.parents) if p.exists())


class TablePool:
    """Memory for in-memory tables, kept when a table is dropped and given to the next one
    that fits, so that a process running many runs one after the other (a sweep's worker)
    does not have the kernel map and zero every new table's pages. A buffer is free again once
    nothing refers to the arrays made from it (numpy's views keep their base alive: the pool
    counts the references to it). It keeps at most ``buffers`` buffers and ``max_bytes``
    bytes of them (None: a quarter of :func:`memory_limit` when asked). Safe to share between
    threads."""

    def __init__(self, buffers: int = 4, max_bytes: int | None = None) -> None:
        self.buffers = buffers
        self.max_bytes = max_bytes
        self.reused = 0  # arrays given from a kept buffer
        self._kept: list[np.ndarray] = []
        self._lock = threading.Lock()

    def _free(self, i: int) -> bool:
        """Whether nothing but the pool refers to its i-th buffer (the references counted:
        the pool's list, and the argument of getrefcount)."""
        return sys.getrefcount(self._kept[i]) == 2

    def array(self, shape: tuple[int, int], dtype: np.dtype) -> np.ndarray:
        """An uninitialised array of this shape and type."""
        nbytes = _nbytes(shape, dtype)
        if nbytes == 0:
            return np.empty(shape, dtype)
        with self._lock:
            fits = [i for i in range(len(self._kept))
                    if self._kept[i].nbytes >= nbytes and self._free(i)]
            if fits:
                self.reused += 1
                buf = self._kept[min(fits, key=lambda i: self._kept[i].nbytes)]
            else:
                limit = self.max_bytes if self.max_bytes is not None else memory_limit() // 4
                buf = np.empty(nbytes, dtype=np.uint8)
                if nbytes <= limit:  # else not kept, and the kept ones stay
                    self._make_room(nbytes, limit)
                    if len(self._kept) < self.buffers and self._bytes() + nbytes <= limit:
                        self._kept.append(buf)
            return buf[:nbytes].view(dtype).reshape(shape)

    def _bytes(self) -> int:
        return sum(b.nbytes for b in self._kept)

    def _make_room(self, nbytes: int, limit: int) -> None:
        """Drop free buffers, the smallest first, until a new one of nbytes fits."""
        while len(self._kept) >= self.buffers or self._bytes() + nbytes > limit:
            free = [i for i in range(len(self._kept)) if self._free(i)]
            if not free:
                return
            del self._kept[min(free, key=lambda i: self._kept[i].nbytes)]

    def __len__(self) -> int:
        return len(self._kept)


@dataclass(frozen=True)
class TableStorage:
    """Where a table goes: in memory if its bytes are at most ``limit`` (None: the
    :func:`memory_limit` when it is allocated), else in a file in ``folder`` (None: the
    temporary folder)."""

    limit: int | None = None
    folder: Path | None = None
    #: where the in-memory arrays come from (None: a new allocation each)
    pool: TablePool | None = field(default=None, compare=False)

    def on_disk(self, nbytes: int) -> bool:
        return nbytes > (memory_limit() if self.limit is None else self.limit)

    def where(self) -> Path:
        return nearest_folder(self.folder) if self.folder else Path(tempfile.gettempdir())

    def arrays(self, shapes: list[tuple[tuple[int, int], np.dtype]],
               what: str) -> tuple[bool, list[np.ndarray]]:
        """Arrays of these shapes and types (uninitialised), all in memory or all on disk by
        their bytes together; whether they are on disk. ``what`` names them in an error."""
        nbytes = sum(_nbytes(shape, dtype) for shape, dtype in shapes)
        if not self.on_disk(nbytes):
            new = self.pool.array if self.pool is not None else np.empty
            return False, [new(shape, dtype) for shape, dtype in shapes]
        folder = self.where()
        return True, [file_array(folder, shape, dtype, what) for shape, dtype in shapes]


def _nbytes(shape: tuple[int, int], dtype: np.dtype) -> int:
    return int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize


def file_array(folder: Path, shape: tuple[int, int], dtype: np.dtype, what: str) -> np.ndarray:
    """An array mapped from a new file in ``folder`` whose blocks are reserved; the file is
    removed from the folder at once (the mapping keeps it until the array is freed)."""
    nbytes = _nbytes(shape, dtype)
    if nbytes == 0:
        return np.empty(shape, dtype)
    fd, name = tempfile.mkstemp(prefix=".cosim-table-", suffix=".bin", dir=folder)
    try:
        try:
            os.posix_fallocate(fd, 0, nbytes)
        except OSError as e:
            if e.errno not in (errno.EOPNOTSUPP, errno.EINVAL):
                raise TableSpaceError(
                    e.errno, f"{what} needs {gib(nbytes)} on disk beyond the memory limit "
                    f"({LIMIT_VARIABLE}), and {folder} cannot hold it ({e.strerror})") from None
            os.ftruncate(fd, nbytes)  # a file system without fallocate: a sparse file
        return np.memmap(name, dtype=dtype, mode="r+", shape=shape)
    finally:
        os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(name)


def plan(tables: Mapping[str, int], folder: Path | None,
         limit: int | None = None) -> dict[str, TableStorage]:
    """The storage of each of an invocation's tables (name -> bytes, in the order they are
    made): in memory while the tables kept so far fit in ``limit`` (None:
    :func:`memory_limit`), the others in a file in ``folder``."""
    left = memory_limit() if limit is None else limit
    out: dict[str, TableStorage] = {}
    for name, nbytes in tables.items():
        in_memory = nbytes <= left
        out[name] = TableStorage(max(left, 0), folder)
        if in_memory:
            left -= nbytes
    return out


def row_chunks(start: int, stop: int, size: int | None = None) -> Iterator[tuple[int, int]]:
    """[start, stop) as chunks [a, b) of at most ``size`` rows (default :data:`CHUNK_ROWS`)."""
    size = size or CHUNK_ROWS
    for a in range(start, stop, size):
        yield a, min(a + size, stop)
