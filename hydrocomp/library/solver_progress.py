"""Progress of an IPOPT solve: iterations, objective and infeasibility while it runs.

IPOPT writes its iteration table (``iter objective inf_pr inf_du ...``) to a file of its own
when given the options ``output_file`` and ``file_print_level``, line by line. Here that file
is a named pipe that a thread reads while the block runs, reporting through the progress
options of `hydrocomp.studies.progress` (on standard error, a line every ``interval``
seconds, the first line of each IPOPT run and the last one always, nothing when quiet)::

    with IpoptProgress("optimal cycle") as progress:
        problem = OptimalControlProblem(..., solver_options=progress.solver_options())
        result = problem.solve()

Reading IPOPT's own log leaves the solver untouched: the same numbers IPOPT prints at
``print_level`` 5, for every IPOPT run inside the block (the phases of a Hessian sequence,
the steps of a continuation), each counted as one more run. IPOPT opens the file when a
solver is created, so the options are for solvers created inside the block (one created
after it finds no file and fails to initialize); a pipe, unlike a plain file, loses nothing
when a second solver opens it while the first one's lines are still unread.
"""

from __future__ import annotations

import os
import re
import select
import shutil
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from ..studies.progress import current_settings

__all__ = ["IpoptIteration", "IpoptProgress", "parse_iteration"]

# "  12r 1.2345678e+02 3.45e-04 1.00e+00  -1.0 ..." (r: IPOPT's restoration phase)
_ITERATION = re.compile(
    r"^\s*(\d+)(r?)\s+([-+]?\d\.\d+e[-+]\d+)\s+(\d\.\d+e[-+]\d+)\s+(\d\.\d+e[-+]\d+)\s")


@dataclass(frozen=True)
class IpoptIteration:
    """One line of IPOPT's iteration table.

    Attributes:
        iteration: IPOPT's iteration number (from 0 in each run).
        objective: the objective as IPOPT sees it (scaled as the problem scales it).
        infeasibility: the primal infeasibility inf_pr (largest constraint violation).
        dual_infeasibility: inf_du.
        restoration: whether the iteration belongs to the restoration phase.
    """

    iteration: int
    objective: float
    infeasibility: float
    dual_infeasibility: float
    restoration: bool = False


def parse_iteration(line: str) -> IpoptIteration | None:
    """The iteration of one line of IPOPT's table, or None for any other line."""
    match = _ITERATION.match(line)
    if match is None:
        return None
    return IpoptIteration(int(match.group(1)), float(match.group(3)), float(match.group(4)),
                          float(match.group(5)), restoration=bool(match.group(2)))


class IpoptProgress:
    """Reports IPOPT's iterations while the block runs (see the module docstring).

    Args:
        description: what is solved, at the start of each line ("optimal cycle").
        poll: seconds between two reads of the log.

    Attributes:
        iterations: every iteration read, in order, over all runs.
        runs: how many IPOPT runs wrote to the log.
    """

    def __init__(self, description: str, *, poll: float = 0.2) -> None:
        self.description = description
        self.poll = poll
        self.iterations: list[IpoptIteration] = []
        self.runs = 0
        self._settings = current_settings()
        self._directory: Path | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._fd = -1
        self._pending = ""
        self._start = time.perf_counter()
        self._last_line = -float("inf")
        self._reported: IpoptIteration | None = None

    @property
    def log(self) -> Path | None:
        """IPOPT's output file, a named pipe (None while quiet or outside the block)."""
        return None if self._directory is None else self._directory / "ipopt.out"

    def solver_options(self) -> dict[str, Any]:
        """The IPOPT options that write the iteration log (none while quiet); give them to
        the problem's ``solver_options``."""
        if self.log is None:
            return {}
        return {"output_file": str(self.log), "file_print_level": 5}

    def __enter__(self) -> IpoptProgress:
        if self._settings.quiet or not hasattr(os, "mkfifo"):  # no named pipes: no progress
            return self
        self._directory = Path(tempfile.mkdtemp(prefix="hydrocomp_ipopt_"))
        os.mkfifo(self.log)
        # Held open for reading throughout: IPOPT's open for writing never waits, and what
        # it writes waits in the pipe until read.
        self._fd = os.open(self.log, os.O_RDONLY | os.O_NONBLOCK)
        self._start = time.perf_counter()
        self._thread = threading.Thread(target=self._follow, name="ipopt-progress",
                                        daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._thread is None:
            return
        self._stop.set()
        self._thread.join()
        self._read()  # what IPOPT wrote after the last poll
        if self.iterations and self._reported is not self.iterations[-1]:
            self._line(self.iterations[-1])
        os.close(self._fd)
        shutil.rmtree(self._directory, ignore_errors=True)  # type: ignore[arg-type]
        self._directory = None
        self._thread = None

    def _follow(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self._fd], [], [], self.poll)
            if ready and not self._read():
                # end of file: no solver holds the pipe open now; wait for the next one
                self._stop.wait(self.poll)

    def _read(self) -> bool:
        """Read what the pipe holds; False at its end (no writer)."""
        data = b""
        while True:
            try:
                chunk = os.read(self._fd, 1 << 16)
            except BlockingIOError:  # a writer, nothing more written yet
                break
            if not chunk:
                break
            data += chunk
        if not data:
            return False
        lines = (self._pending + data.decode(errors="replace")).split("\n")
        self._pending = lines.pop()  # a line IPOPT has not finished writing
        for line in lines:
            found = parse_iteration(line)
            if found is None:
                continue
            first = found.iteration == 0 and not found.restoration
            if first:
                self.runs += 1
            self.iterations.append(found)
            self._line(found, force=first)
        return True

    def _line(self, it: IpoptIteration, force: bool = True) -> None:
        now = time.perf_counter()
        if not force and now - self._last_line < self._settings.interval:
            return
        self._last_line = now
        self._reported = it
        run = f" (run {self.runs})" if self.runs > 1 else ""
        phase = ", restoration" if it.restoration else ""
        elapsed = now - self._start
        text = (f"{self.description}: iteration {it.iteration}{run}, objective "
                f"{it.objective:.6g}, infeasibility {it.infeasibility:.2e}{phase}, "
                f"elapsed {elapsed:.0f} s")
        stream: IO[str] = self._settings.stream or _stderr()
        print(text, file=stream, flush=True)


def _stderr() -> IO[str]:
    import sys

    return sys.stderr
