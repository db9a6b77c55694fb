"""The FMUs' log messages, into Python's :mod:`logging` instead of fmpy's prints.

Every instance gives its messages to a *sink*, ``sink(status, message)``; the default
(:func:`log_sink`) logs ``"<instance>: <message>"`` to the ``cosim.fmu`` logger at the level of
the message's FMI status (OK: DEBUG, Warning and Discard: WARNING, Error: ERROR, Fatal:
CRITICAL, Pending: INFO). So a command shows an FMU's warnings the way it shows its own (on
standard error, never mixed into the results on standard output), a caller may keep them (the
dry pass reports what an FMU said when it refused its parameters; a sweep case counts them in
its row), and a worker process can keep them quiet.

FMI 3.0 takes a logging function per instance. FMI 2.0's logger is variadic, which ctypes
cannot receive: fmpy's native proxy formats the message and calls one Python function for all
the FMI 2.0 instances of the process, so each instance's callbacks carry a number of its own
as their ``componentEnvironment``, which :class:`_Fmi2Routes` maps to the instance's sink. A
message with a number it does not know (an instance that fmpy made with its own callbacks) is
printed as fmpy prints it. The proxy holds one Python function for the whole process: code
that gives fmpy's proxy another one later (``fmpy.simulate_fmu(logger=...)``) takes the FMI 2.0
messages of these instances too. Where fmpy has no proxy library for the platform, FMI 2.0
instances get fmpy's own callbacks, which print.
"""

from __future__ import annotations

import itertools
import logging
import threading
from collections.abc import Callable
from ctypes import byref
from typing import Any

from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

#: where the FMUs' messages go by default
LOG = logging.getLogger("cosim.fmu")
#: FMI status (OK, Warning, Discard, Error, Fatal, Pending) -> logging level
LEVELS = (logging.DEBUG, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL,
          logging.INFO)
_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")
#: FMI's statuses of an error
ERRORS = (3, 4)

Sink = Callable[[int, str], None]


def log_sink(instance_name: str) -> Sink:
    """The default sink: the ``cosim.fmu`` logger, the instance's name before the message."""
    def sink(status: int, message: str) -> None:
        LOG.log(LEVELS[status] if 0 <= status < len(LEVELS) else logging.ERROR, "%s: %s",
                instance_name, message)
    return sink


def _text(message: bytes | None) -> str:
    return message.decode("utf-8", "replace") if message else ""


class _Fmi2Routes:
    """The FMI 2.0 instances' sinks by the number their callbacks carry (module doc)."""

    def __init__(self) -> None:
        self._sinks: dict[int, Sink] = {}
        self._numbers = itertools.count(1)
        self._lock = threading.Lock()
        self._python = fmi2CallbackLoggerTYPE(self._log)
        self._proxy: Any = None  # fmpy's native proxy, once it calls self._python
        self._no_proxy = False   # fmpy has none for this platform

    def callbacks(self, sink: Sink) -> tuple[fmi2CallbackFunctions, int]:
        """Callbacks for a new instance whose messages go to ``sink``, and their number (give
        it back with :meth:`release` once the instance is freed; 0: fmpy's own callbacks,
        which print, where fmpy has no proxy)."""
        cb = fmi2CallbackFunctions()
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        with self._lock:
            if self._proxy is None and not self._no_proxy:
                try:
                    from fmpy.logging import addLoggerProxy  # fmpy's native library
                except Exception:  # noqa: BLE001 - no library for this platform: fmpy prints
                    self._no_proxy = True
                else:
                    cb.logger = self._python
                    addLoggerProxy(byref(cb))  # the proxy now calls self._python
                    self._proxy = cb.logger
            if self._no_proxy:
                return defaultCallbacks, 0
            number = next(self._numbers)
            self._sinks[number] = sink
            cb.componentEnvironment = number
            cb.logger = self._proxy
        return cb, number

    def release(self, number: int) -> None:
        with self._lock:
            self._sinks.pop(number, None)

    def _log(self, environment: int | None, instance_name: bytes | None, status: int,
             category: bytes | None, message: bytes | None) -> None:
        with self._lock:
            sink = self._sinks.get(environment or 0)
        if sink is not None:
            sink(status, _text(message))
        else:
            label = _LABELS[status] if 0 <= status < len(_LABELS) else str(status)
            print(f"[{label}] {_text(message)}")


#: the process's one FMI 2.0 router (fmpy's proxy is one per process)
FMI2_ROUTES = _Fmi2Routes()


def fmi3_logger(sink: Sink) -> Callable[[Any, int, bytes | None, bytes | None], None]:
    """An FMI 3.0 instance's logging function (fmpy's ``logMessage``) for ``sink``."""
    def log_message(environment: Any, status: int, category: bytes | None,
                    message: bytes | None) -> None:
        sink(status, _text(message))
    return log_message
