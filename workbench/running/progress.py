"""Progress of a long loop on stderr: a tqdm bar on a terminal, a plain line now and then elsewhere.

``workbench run`` shows the items (rows, or studies) done and failed, the time elapsed and an
ETA. The ETA counts from when the first item finished, not from the start: before it the workers
start up and compile (seconds to a minute on a loaded machine), and a rate that includes that
time predicts hours for a run of minutes. On a terminal the line is tqdm's, redrawn in place; when
stderr is not a terminal (a log file, CI) it is one plain line every :data:`EVERY` seconds and
one at the end, so that a log reads as lines instead of one line of carriage returns.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

from tqdm import tqdm

EVERY = 10.0
"""Seconds between the plain lines written when stderr is not a terminal."""

SAME_BATCH = 0.5
"""Seconds: items that finish this soon after the first one came with it (the seeds of one
batch) and count, like it, as set-up time in the ETA's rate."""

BAR = "{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} {unit} [{elapsed} elapsed{postfix}]"
"""tqdm's bar without its own rate and remaining time, which count the set-up time."""


def eta(first: tuple[float, int] | None, now: float, done: int, total: int) -> float | None:
    """Seconds left for ``total - done`` items at the rate since ``first``, the (time, items
    done) when the first items finished; ``None`` until an item has finished after those."""
    if first is None or done <= first[1] or now <= first[0]:
        return None
    return (total - done) * (now - first[0]) / (done - first[1])


def duration(seconds: float) -> str:
    """``35 s`` under a minute, else ``1:40`` (m:ss) or ``1:02:03`` (h:mm:ss)."""
    whole = round(seconds)
    if whole < 60:
        return f"{whole} s"
    hours, rest = divmod(whole, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


class Progress:
    """Items done of ``total`` (``done`` of them before this run), with failures and an ETA.

    Use as a context manager; call :meth:`advance` as each item finishes and, optionally,
    :meth:`running` to name the item under way. ``quiet`` shows nothing; ``stream`` (stderr by
    default) and ``clock`` are there for tests."""

    def __init__(
        self,
        total: int,
        desc: str,
        unit: str,
        *,
        done: int = 0,
        quiet: bool = False,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self.done, self.failed, self.current = done, 0, ""
        self._stream = sys.stderr if stream is None else stream
        self._clock = clock
        self._start = self._printed = clock()
        self._first: tuple[float, int] | None = None
        terminal = not quiet and self._stream.isatty()
        self._bar = (
            tqdm(
                total=total,
                initial=done,
                desc=desc,
                unit=unit,
                file=self._stream,
                bar_format=BAR,
                dynamic_ncols=True,
                postfix=self._status(self._start),
            )
            if terminal
            else None
        )
        self._lines = not quiet and not terminal
        if self._lines and done < total:  # else close writes the one line
            self._write(self._start)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def running(self, name: str) -> None:
        """Name the item under way (shown after the ETA until it finishes)."""
        self.current = name
        now = self._clock()
        if self._bar is not None:
            self._bar.set_postfix_str(self._status(now))
        self._tick(now)

    def advance(self, failed: bool = False) -> None:
        """One more item finished (``failed`` if it did)."""
        now = self._clock()
        self.done += 1
        self.failed += bool(failed)
        self.current = ""
        if self._first is None or now - self._first[0] < SAME_BATCH:
            self._first = (now if self._first is None else self._first[0], self.done)
        if self._bar is not None:
            self._bar.set_postfix_str(self._status(now), refresh=False)
            self._bar.update()
        self._tick(now)

    def close(self) -> None:
        """End the bar, or write the last plain line."""
        if self._bar is not None:
            self._bar.close()
        elif self._lines:
            self._write(self._clock(), final=True)

    def _status(self, now: float) -> str:
        """What follows the counts on the bar: ``0 failed, ETA 1:40, now paper_fig7``."""
        return ", ".join([f"{self.failed} failed", *self._outlook(now)])

    def _line(self, now: float, final: bool = False) -> str:
        """The plain line: ``compare: 120/450 rows, 0 failed, 35 s elapsed, ETA 1:40``; the
        ``final`` one without the ETA."""
        return ", ".join(
            [
                f"{self.desc}: {self.done}/{self.total} {self.unit}",
                f"{self.failed} failed",
                f"{duration(now - self._start)} elapsed",
                *([] if final else self._outlook(now)),
            ]
        )

    def _outlook(self, now: float) -> list[str]:
        """The ETA and, if named, the item under way; nothing once every item is done."""
        if self.done >= self.total:
            return []
        left = eta(self._first, now, self.done, self.total)
        return ["ETA ?" if left is None else f"ETA {duration(left)}"] + (
            [f"now {self.current}"] if self.current else []
        )

    def _tick(self, now: float) -> None:
        """Write a plain line if :data:`EVERY` seconds have passed since the last one (and items
        remain: :meth:`close` writes the last line)."""
        if self._lines and now - self._printed >= EVERY and self.done < self.total:
            self._write(now)

    def _write(self, now: float, final: bool = False) -> None:
        print(self._line(now, final), file=self._stream, flush=True)
        self._printed = now
