"""Progress of batched work on stderr: a bar on a terminal, one line per update elsewhere.

The first update of a run includes the compilation of its program, so the rate shown is
measured from the end of the first update on ("compiling" until then), and the
compilation time is shown apart.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """A progress report of ``total`` units (grid points, trajectories, chunks).

    Arguments:
        label: what is being done (``"sweep paper3d"``).
        total: the number of units.
        unit: their name in the report (``"points"``).
        enabled: ``False`` prints nothing.
        stream: where to write (default ``sys.stderr``).

    Use ``update(done)`` after each finished part and ``close()`` at the end.
    """

    def __init__(self, label: str, total: int, unit: str = "points", enabled: bool = True,
                 stream=None):
        self.label, self.total, self.unit = label, int(total), unit
        self.enabled = bool(enabled)
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.first: tuple[float, int] | None = None  # (time, done) at the end of the first part
        self.bar = None
        if self.enabled and getattr(self.stream, "isatty", lambda: False)():
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=self.total, desc=label, unit=f" {unit}",
                                file=self.stream, dynamic_ncols=True, leave=True)
                self.bar.set_postfix_str("compiling (cached on disk for the next run)")
            except ImportError:  # no tqdm: line-by-line reports
                self.bar = None
        elif self.enabled:
            print(f"[{label}] {self.total} {unit}: compiling (cached on disk for the next run)",
                  file=self.stream, flush=True)

    def rate(self, done: int, now: float) -> float | None:
        """Units per second since the end of the first part (``None`` before there is one)."""
        if self.first is None or now <= self.first[0] or done <= self.first[1]:
            return None
        return (done - self.first[1]) / (now - self.first[0])

    def update(self, done: int, note: str = "") -> None:
        """``done`` units are finished in all (``note``: extra text for the report)."""
        now = time.perf_counter()
        first = self.first is None
        if first:
            self.first = (now, done)
        if not self.enabled:
            return
        el = now - self.t0
        rate = self.rate(done, now)
        if rate:
            speed = f"{rate:.0f} {self.unit}/s, ETA {(self.total - done) / rate:.0f} s"
        elif first:
            speed = f"first part with compilation {el:.1f} s"
        else:
            speed = "measuring"
        if self.bar is not None:
            self.bar.n = done
            self.bar.set_postfix_str(speed + (f", {note}" if note else ""), refresh=True)
            return
        print(f"[{self.label}] {done}/{self.total} {self.unit}, {el:.1f} s ({speed})"
              + (f" {note}" if note else ""), file=self.stream, flush=True)

    def close(self) -> None:
        """End the report with the total time."""
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        if self.bar is not None:
            self.bar.close()
        comp = "" if self.first is None else f", first part with compilation " \
            f"{self.first[0] - self.t0:.1f} s"
        print(f"[{self.label}] done: {self.total} {self.unit} in {el:.1f} s{comp}",
              file=self.stream, flush=True)
