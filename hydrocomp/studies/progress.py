"""Progress of long jobs: a tqdm bar (count, rate, time left) on a terminal, plain periodic
lines otherwise (logs, CI, pipes), nothing when quiet.

Commands set the options once for everything they run::

    with progress_settings(quiet=args.quiet):
        run_the_study()

and the loops report through `Progress` or `track`, without passing options down.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass, replace
from typing import IO, Any, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class ProgressSettings:
    """How progress is shown.

    Attributes:
        quiet: show nothing (the environment variable ``HYDROCOMP_QUIET=1`` sets the default).
        stream: where to write (default: standard error at the time of writing).
        interval: seconds between two plain lines (the first and the last are always
            written).
        terminal: force the tqdm bar (True) or the plain lines (False); None asks the
            stream whether it is a terminal.
    """

    quiet: bool = False
    stream: IO[str] | None = None
    interval: float = 10.0
    terminal: bool | None = None


_SETTINGS: ContextVar[ProgressSettings | None] = ContextVar("hydrocomp_progress", default=None)


def current_settings() -> ProgressSettings:
    """The options in force (defaults: shown, on standard error, quiet if the environment
    says ``HYDROCOMP_QUIET=1``)."""
    settings = _SETTINGS.get()
    if settings is None:
        settings = ProgressSettings(quiet=os.environ.get("HYDROCOMP_QUIET", "") not in ("", "0"))
    return settings


@contextlib.contextmanager
def progress_settings(**changes: Any) -> Iterator[ProgressSettings]:
    """Change the progress options (fields of `ProgressSettings`) inside the block."""
    settings = replace(current_settings(), **changes)
    token = _SETTINGS.set(settings)
    try:
        yield settings
    finally:
        _SETTINGS.reset(token)


def _format_seconds(seconds: float) -> str:
    if not seconds < float("inf"):
        return "?"
    seconds = int(round(seconds))
    return f"{seconds // 60}:{seconds % 60:02d}" if seconds >= 60 else f"{seconds} s"


class Progress:
    """Counts finished items of a job of `total` items.

    ``update(n, failed=k)`` reports n more items, k of them failed. Use it as a context
    manager, or call `close` at the end (which writes the last line).
    """

    def __init__(self, total: int, description: str, *, unit: str = "point",
                 initial: int = 0) -> None:
        self.total = int(total)
        self.description = description
        self.unit = unit
        self.count = int(initial)
        self.failed = 0
        self._initial = int(initial)
        self._settings = current_settings()
        self._start = time.perf_counter()
        self._last_line = -float("inf")
        self._closed = False
        self._bar = None
        if self._settings.quiet:
            return
        stream = self._stream()
        terminal = self._settings.terminal
        if terminal is None:
            terminal = bool(getattr(stream, "isatty", lambda: False)())
        if terminal:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=self.total, initial=self.count, desc=description,
                             unit=unit, file=stream, dynamic_ncols=True)
        else:
            self._line(force=True)

    def _stream(self) -> IO[str]:
        return self._settings.stream or sys.stderr

    def _line(self, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and now - self._last_line < self._settings.interval:
            return
        self._last_line = now
        elapsed = now - self._start
        done = self.count - self._initial
        rate = done / elapsed if elapsed > 0 and done else 0.0
        left = (self.total - self.count) / rate if rate > 0 else float("inf")
        share = 100.0 * self.count / self.total if self.total else 100.0
        text = (f"{self.description}: {self.count}/{self.total} {self.unit}s ({share:.0f} %)"
                f", {rate:.3g} {self.unit}s/s, elapsed {_format_seconds(elapsed)}")
        if self.count < self.total:
            text += f", about {_format_seconds(left)} left"
        if self.failed:
            text += f", {self.failed} failed"
        stream = self._stream()
        print(text, file=stream, flush=True)

    def update(self, n: int = 1, *, failed: int = 0) -> None:
        self.count += n
        self.failed += failed
        if self._settings.quiet:
            return
        if self._bar is not None:
            self._bar.update(n)
            if failed:
                self._bar.set_postfix(failed=self.failed)
        else:
            self._line(force=self.count >= self.total)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
        elif not self._settings.quiet and self.count < self.total:
            self._line(force=True)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def track(items: Iterable[T], description: str, *, total: int | None = None,
          unit: str = "step") -> Iterator[T]:
    """Iterate over `items`, reporting each one as finished when the next is asked for."""
    if total is None:
        total = len(items)  # type: ignore[arg-type]
    with Progress(total, description, unit=unit) as progress:
        for item in items:
            yield item
            progress.update()


__all__ = ["Progress", "ProgressSettings", "current_settings", "progress_settings", "track"]
