"""``paper-fig13``: interpolation by reparameterising the state trajectory.

After learning ``cyclic-square`` under the paper's rule (:data:`~methods.sequential_network.params.PAPER`),
the state oscillator's phase angle ``atan(xi / mu)`` is cut to a quarter, as the paper does
("modulated so as to change the phase angle by one-fourth"), its modulus ``r`` unchanged, and
the network runs 16 outputs for the 4-button cycle (the state "updated four times more
frequently"): the state advances a quarter of a learned step per output, so three outputs fall
between each pair of learned positions.

The learned positions are the endpoints of the network's ordinary recall (four outputs, the
learned phase). Measured per seed: how far every fourth output of the reparameterised run lies
from its learned position, and for every in-between output its distance to the straight segment
joining its two learned positions and its projection's fraction along it; it lies *between*
them if that distance is at most :data:`BETWEEN` of the segment's length and the projection falls
on the segment. Beside it (ablations): the modulus set to ``r^(1/4)`` as well, so that four
quarter steps compose to one learned step (``M^(1/4)``; with ``r`` unchanged the orbit decays
four times as fast per cycle), and both variants on networks learned at the defaults.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import PAPER
from studies._paper import learn, setting_params, shown_seed
from workbench.figures import save_figure
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy, Reading, Rule
from workbench.standard_tasks import load_task

SPLIT = 4  # outputs per learned step
BETWEEN = 0.25
"""An in-between endpoint lies between its two learned positions if its distance to the segment
joining them is at most this fraction of the segment's length (0.1 workspace units for the
square's side of 0.4) and its projection falls on the segment."""
SHARE = 0.9
"""The share of in-between endpoints that must lie between their learned positions."""

LEARNERS: dict[str, dict] = {"paper's rule": dict(PAPER), "defaults": {}}
"""The networks reparameterised, by the overrides they learned with: the first is the reading's."""
VARIANTS = ("phase / 4", "phase / 4, r^(1/4)")
"""The reparameterisations: the first is the paper's (the phase alone), the reading's."""


def _judge(numbers, between: float, share: float, every_seed: bool = False) -> str:
    """``supported`` if the share of in-between endpoints lying within ``between`` x the segment's
    length of it (the median over seeds, or the least with ``every_seed``) is at least ``share``
    and every fourth output lies within ``between`` x the side of its learned position (median
    over seeds of the largest distance); ``partly supported`` if the in-between endpoints are
    between but the learned positions are not kept, or if at least half are between; else
    ``not supported``."""
    tag = f"{between:g}"
    interpolated = numbers[f"{'least' if every_seed else 'median'} share between at {tag}"]
    kept = numbers["median largest distance to the learned positions / side"] <= between
    if interpolated >= share and kept:
        return "supported"
    return "partly supported" if interpolated >= share or interpolated >= 0.5 else "not supported"


RULE = Rule(
    reading=Reading(
        "on the paper's reparameterisation (phase / 4, r unchanged, 16 outputs) of networks learned under the "
        f"paper's rule: supported if in the median seed >= {SHARE:.0%} of the in-between endpoints lie between "
        f"their two learned positions (distance to the segment joining them <= {BETWEEN} x its length, i.e. "
        f"0.1 for the side 0.4, projection on the segment) and every fourth output lies within {BETWEEN} x the "
        "side of its learned position (median over seeds of the largest distance); partly supported if the "
        "in-between endpoints are between but the learned positions are not kept, or if >= 50% are between; "
        "otherwise not supported",
        lambda n: _judge(n, BETWEEN, SHARE)),
    stricter=Reading(f"as the reading with 0.1 x the length (0.04) in place of {BETWEEN} x, and >= {SHARE:.0%} "
                     "in every seed", lambda n: _judge(n, 0.1, SHARE, every_seed=True)),
    looser=Reading(f"as the reading with 0.5 x the length (0.2: nearer its own segment than the square's centre) "
                   "and >= 75% between", lambda n: _judge(n, 0.5, 0.75)),
)
THRESHOLDS = (0.1, BETWEEN, 0.5)
"""The fractions of the segment's length the three readings count as between."""
