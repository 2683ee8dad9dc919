"""Progress on stderr: the ETA from the first finished item, plain lines where there is no terminal."""

from __future__ import annotations

import io

import pytest

from workbench.running.progress import EVERY, Progress, duration, eta


class Clock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_eta_counts_from_the_first_finished_item_not_from_the_start():
    # 60 s of start-up, then one row a second: 10 rows after the first, 89 to go
    assert eta((60.0, 1), 70.0, 11, 100) == pytest.approx(89.0)
    assert eta((60.0, 1), 60.0, 1, 100) is None  # no rate yet from one item
    assert eta(None, 5.0, 0, 100) is None
    assert eta((60.0, 1), 70.0, 100, 100) == 0.0


def test_durations_read_as_seconds_then_clock_times():
    assert [duration(s) for s in (0.4, 35, 59.6, 100, 3723)] == ["0 s", "35 s", "1:00", "1:40", "1:02:03"]


def test_without_a_terminal_it_writes_a_plain_line_every_few_seconds_and_at_the_end():
    clock, log = Clock(), io.StringIO()
    with Progress(13, "compare", "rows", done=3, stream=log, clock=clock) as progress:
        clock.now += 60  # workers start and compile
        for row in range(10):  # then a row every EVERY / 5 seconds
            progress.advance(failed=row == 3)
            clock.now += EVERY / 5
    text = log.getvalue()
    assert "\r" not in text and text.endswith("\n")
    assert text.splitlines() == [
        "compare: 3/13 rows, 0 failed, 0 s elapsed, ETA ?",
        "compare: 4/13 rows, 0 failed, 1:00 elapsed, ETA ?",  # EVERY seconds since the last line
        "compare: 9/13 rows, 1 failed, 1:10 elapsed, ETA 8 s",  # 5 rows in 10 s since the first: 4 to go
        "compare: 13/13 rows, 1 failed, 1:20 elapsed",
    ]


def test_on_a_terminal_it_is_a_tqdm_bar_with_failures_and_the_eta():
    clock, screen = Clock(), Terminal()
    with Progress(4, "paper", "studies", stream=screen, clock=clock) as progress:
        progress.running("paper_fig7")
        clock.now += 30
        progress.advance()
        progress.running("paper_fig9")
        clock.now += 2
        progress.advance(failed=True)
        progress.running("paper_fig10")
    drawn = screen.getvalue().split("\r")
    assert len(drawn) > 2 and drawn[-1].endswith("\n")  # redrawn in place, then left on its line
    assert "2/4 studies" in drawn[-1] and "1 failed, ETA 4 s, now paper_fig10" in drawn[-1], drawn


def test_a_run_with_nothing_left_to_do_writes_one_line():
    clock, log = Clock(), io.StringIO()
    with Progress(12, "compare", "rows", done=12, stream=log, clock=clock):
        clock.now += 2
    assert log.getvalue() == "compare: 12/12 rows, 0 failed, 2 s elapsed\n"


def test_quiet_writes_nothing():
    log = io.StringIO()
    with Progress(3, "compare", "rows", quiet=True, stream=log) as progress:
        progress.advance()
    assert log.getvalue() == ""
