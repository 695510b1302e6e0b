"""What a run prints on the console, and what only its log file keeps.

- ``Progress`` / ``track``: the progress of a long loop (the closed loop, the data generation).
  In a terminal (the stream is a TTY) a tqdm bar; otherwise (a log file, a sweep's job, CI)
  one line every ``EVERY_S`` seconds, ``closed loop: 120/282 step (43%), 1m05s elapsed, ~1m25s
  left``, through the ``romexp.progress`` logger (so it lands in the job's log file too), or on
  the stream when logging is not configured. Never the carriage-return updates of a bar, which
  a log file keeps as one ever-growing line.
- ``ConsoleFilter``: the filter of the console handler of Hydra's job logging (config.yaml,
  ``hydra.job_logging``): romexp's own records at their level, other libraries' (MLflow,
  alembic, matplotlib, ...) and the Python warnings they raise (``py.warnings``: scipy's
  ``OptimizeWarning`` with its source path) only from ERROR. The file handler has no filter:
  the job's log file (``<run dir>/<job>.log``) keeps every record.
- ``capture_warnings()``: Python warnings become ``py.warnings`` log records (as
  ``logging.captureWarnings`` makes them), marked when romexp's own code raised them, so that
  the filter above decides where they go.
"""

from __future__ import annotations

import logging
import os
import sys
import time
import warnings
from collections.abc import Iterable, Iterator
from types import FrameType
from typing import Any, TextIO

EVERY_S = float(os.environ.get("ROMEXP_PROGRESS_EVERY_S", "30"))
log = logging.getLogger("romexp.progress")
PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep  # where romexp's own warnings come from


def is_tty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except Exception:  # closed or replaced streams
        return False


def _hms(seconds: float) -> str:
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else (f"{m}m{s:02d}s" if m else f"{s}s")


class Progress:
    """A progress report over ``total`` units (module docstring): ``update(n)``, ``set_postfix``, ``close``."""

    def __init__(
        self,
        total: int,
        desc: str,
        unit: str = "it",
        enabled: bool = True,
        every_s: float | None = None,
        stream: TextIO | None = None,
    ):
        self.total, self.desc, self.unit = int(total), desc, unit
        self.stream = stream if stream is not None else sys.stderr
        self.every_s = EVERY_S if every_s is None else float(every_s)
        self.mode = "off" if not enabled else ("bar" if is_tty(self.stream) else "lines")
        self.n = 0
        self.postfix: dict[str, Any] = {}
        self.t0 = self.last = time.monotonic()
        self.lines = 0
        self._bar = None
        if self.mode == "bar":
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, desc=desc, unit=unit, leave=False, file=self.stream)

    def update(self, n: int = 1) -> None:
        self.n += n
        if self._bar is not None:
            self._bar.update(n)
        elif self.mode == "lines":
            now = time.monotonic()
            if now - self.last >= self.every_s:
                self.last = now
                self._line(now=now)

    def set_postfix(self, **values) -> None:
        self.postfix = values
        if self._bar is not None:
            self._bar.set_postfix(refresh=False, **values)

    def line(self, final: bool = False, now: float | None = None) -> str:
        """The one-line report: 'desc: n/total unit (p%), elapsed, ~left [k=v ...]'."""
        el = (time.monotonic() if now is None else now) - self.t0
        pct = 100.0 * self.n / self.total if self.total else 100.0
        if final:
            tail = f"done in {_hms(el)}"
        else:
            left = el * (self.total - self.n) / self.n if self.n else float("nan")
            tail = f"{_hms(el)} elapsed" + (f", ~{_hms(left)} left" if self.n else "")
        extra = "".join(f", {k}={v}" for k, v in self.postfix.items())
        return f"{self.desc}: {self.n}/{self.total} {self.unit} ({pct:.0f}%), {tail}{extra}"

    def _line(self, final: bool = False, now: float | None = None) -> None:
        self.lines += 1
        text = self.line(final, now)
        if logging.getLogger().hasHandlers() or log.hasHandlers():
            log.info(text)
        else:  # no logging configured (a script, a notebook): the stream itself
            print(text, file=self.stream, flush=True)

    def close(self, finished: bool = True) -> None:
        """End the report; ``finished=False`` (an error, an interrupt) prints no 'done' line."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.mode == "lines" and self.lines and finished:  # a report that printed progress says when it ended
            self._line(final=True)
        self.mode = "off"

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(finished=exc_type is None)


def track(iterable: Iterable, total: int, desc: str, unit: str = "it", enabled: bool = True, **kw) -> Iterator:
    """``iterable`` with a ``Progress`` report (closed when the loop ends or the generator is closed)."""
    p = Progress(total, desc, unit, enabled, **kw)
    finished = False
    try:
        for item in iterable:
            yield item
            p.update()
        finished = True
    finally:  # an error or an interrupt in the loop (the generator closed early): no 'done' line
        p.close(finished)


class ConsoleFilter(logging.Filter):
    """Keep romexp's records (``romexp.*``, ``__main__``) and other libraries' from ERROR (module docstring)."""

    def __init__(self, own: tuple[str, ...] = ("romexp", "__main__"), level: int | str = logging.ERROR):
        super().__init__()
        self.own = own
        self.level = logging.getLevelName(level) if isinstance(level, str) else int(level)

    def filter(self, record: logging.LogRecord) -> bool:
        name = record.name
        if name == "py.warnings":  # romexp's own warnings shown, a library's only in the log file
            return bool(getattr(record, "romexp_own", False))
        if any(name == o or name.startswith(o + ".") for o in self.own):
            return True
        return record.levelno >= self.level


def _warn_site() -> str:
    """The file of the code that called ``warnings.warn`` (not the ``stacklevel`` caller it names)."""
    f: FrameType | None = sys._getframe(1)
    skip = (os.path.abspath(__file__), os.path.abspath(warnings.__file__))
    while f is not None and os.path.abspath(f.f_code.co_filename) in skip:
        f = f.f_back
    return os.path.abspath(f.f_code.co_filename) if f is not None else ""


def _showwarning(message, category, filename, lineno, file=None, line=None) -> None:
    if file is not None:  # an explicit stream: as Python does
        _ORIGINAL_SHOWWARNING[0](message, category, filename, lineno, file, line)
        return
    text = warnings.formatwarning(message, category, filename, lineno, line).rstrip()
    own = _warn_site().startswith(PACKAGE_DIR)
    logging.getLogger("py.warnings").warning("%s", text, extra={"romexp_own": own})


_ORIGINAL_SHOWWARNING = [warnings.showwarning]


def capture_warnings() -> None:
    """Python warnings as ``py.warnings`` log records marked ``romexp_own`` when romexp's code raised
    them (scipy's ``OptimizeWarning`` from ``curve_fit`` is scipy's, wherever the call came from);
    the console filter shows romexp's, the log file keeps all."""
    if warnings.showwarning is not _showwarning:
        _ORIGINAL_SHOWWARNING[0] = warnings.showwarning
        warnings.showwarning = _showwarning
