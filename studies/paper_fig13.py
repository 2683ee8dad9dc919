"""``paper-fig13``: interpolation by reparameterising the state trajectory.

After learning ``cyclic-square``, the state oscillator's phase angle ``atan(xi / mu)`` is cut to
a quarter and the network runs 16 outputs for the 4-button cycle: the state advances a quarter
of a learned step per output, so three outputs fall between each pair of learned postures. The
modulus ``r`` becomes ``r^(1/4)``, so that four quarter steps of the oscillator compose to one
learned step (``M^(1/4)``; with ``r`` unchanged the orbit decays four times as fast and the
cycle shrinks). Measured per seed: the endpoint error at the learned positions (every fourth
output), the in-between endpoints' distance to the straight segments joining the buttons, and
the share of in-between endpoints that lie on their own segment's stretch (their projection
falls between its two buttons).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from studies._paper import learn, shown_seed
from workbench.figures import save_figure
from workbench.plotting import draw_sequence
from workbench.reproduction import Finding, Measure, PaperStudy
from workbench.standard_tasks import load_task

SPLIT = 4  # outputs per learned step


def segment_offsets(points: np.ndarray, buttons: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For in-between endpoint ``k`` (not a multiple of SPLIT), its distance to the segment from
    button ``k // SPLIT`` to the next (cyclic), and its projection's fraction along it."""
    distances, fractions = [], []
    for k, point in enumerate(points):
        if k % SPLIT == 0:
            continue
        a, b = buttons[k // SPLIT], buttons[(k // SPLIT + 1) % len(buttons)]
        t = float(np.dot(point - a, b - a) / np.dot(b - a, b - a))
        distances.append(float(np.linalg.norm(point - (a + np.clip(t, 0, 1) * (b - a)))))
        fractions.append(t)
    return np.array(distances), np.array(fractions)


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("cyclic-square")
    method, solutions, metrics = learn(task, seeds, quick)
    dynamics = method.learned_.net.dynamics
    phase, radius = math.atan2(dynamics.xi, dynamics.mu), math.hypot(dynamics.mu, dynamics.xi)
    xs = method.recall(task, n_steps=SPLIT * len(task.sequences[0]), phase=phase / SPLIT,
                       radius=radius ** (1 / SPLIT))[0]
    buttons = np.array([step.target for step in task.sequences[0].steps])
    rows = []
    for seed, x, metric in zip(seeds, xs, metrics):
        points = task.plant.fk(x)
        learned_error = np.linalg.norm(points[::SPLIT] - buttons, axis=1).max()
        distance, fraction = segment_offsets(points, buttons)
        rows.append({"seed": seed, "learned_satisfied": metric.satisfied, "error_at_learned": learned_error,
                     "max_segment_distance": distance.max(), "mean_segment_distance": distance.mean(),
                     "share_between": float(np.mean((fraction > 0) & (fraction < 1)))})
    table = pd.DataFrame(rows)
    side = float(np.linalg.norm(buttons[1] - buttons[0]))
    measures = [
        Measure.of("error at the learned positions (every 4th output)", table.error_at_learned),
        Measure.of("largest distance of an in-between endpoint to its segment", table.max_segment_distance),
        Measure.of("mean distance of the in-between endpoints to their segments", table.mean_segment_distance),
        Measure.of("share of in-between endpoints between their two buttons", table.share_between),
    ]
    share, far = float(table.share_between.median()), float(table.max_segment_distance.median())
    supported = bool(share >= 0.9 and far < 0.5 * side)
    verdict = (f"{share:.0%} of the in-between endpoints lie between their two buttons (median over seeds), at "
               f"most {far:.3f} from the straight segment (side {side:g}); the learned positions are reached "
               f"within {table.error_at_learned.median():.3f}.")
    k, which = shown_seed(table.max_segment_distance, seeds, "the largest distance to a segment")
    headline = (f"{share:.0%} of in-between endpoints between their buttons, at most {far:.3f} off the segment; "
                f"learned positions within {table.error_at_learned.median():.3f}")
    data = {"which": np.array(which), "postures": np.asarray(xs[k])}
    return Finding(measures, verdict, headline, table, data, supported=supported)


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 13: the arm at every output of the reparameterised cycle (``postures``, 16 x dof),
    and its endpoint path, for the seed ``which`` names."""
    task, x, which = load_task("cyclic-square"), data["postures"], data["which"]
    buttons = np.array([step.target for step in task.sequences[0].steps])
    figure = Figure(figsize=(9, 4.2), layout="constrained")
    left, right = figure.subplots(1, 2)
    draw_sequence(left, task, task.sequences[0], x, "16 outputs, phase / 4")
    points = task.plant.fk(x)
    loop = np.vstack([buttons, buttons[:1]])
    right.plot(loop[:, 0], loop[:, 1], ":", color="0.5", label="straight segments")
    path = np.vstack([points, points[:1]])
    right.plot(path[:, 0], path[:, 1], "-", color="tab:blue", label="endpoint path")
    between = np.delete(points, slice(None, None, SPLIT), 0)
    right.plot(between[:, 0], between[:, 1], "o", color="tab:blue", ms=4, label="in-between outputs")
    right.plot(points[::SPLIT, 0], points[::SPLIT, 1], "s", color="navy", ms=6, label="learned positions")
    right.plot(buttons[:, 0], buttons[:, 1], "o", mfc="none", mec="crimson", ms=12, mew=1.5, label="buttons")
    right.set_aspect("equal")
    right.grid(alpha=0.3)
    right.legend(fontsize=7)
    right.set_xlabel("x (workspace units)", fontsize=8)
    right.set_ylabel("y (workspace units)", fontsize=8)
    right.set_title("the manipulator interpolates between learned positions", fontsize=9)
    figure.suptitle(f"Figure 13: performance when the state trajectory is reparameterised ({which})", fontsize=10)
    return save_figure(figure, figures / "fig13_interpolation")


STUDY = PaperStudy(
    name="paper-fig13",
    figure="Fig. 13",
    claim="the weights mu and xi were modulated so as to change the phase angle by one-fourth. Also, the "
          "state units were updated four times more frequently than the remainder of the network ... the "
          "manipulator automatically interpolates between the learned positions.",
    short_claim="A quarter phase step makes the arm interpolate between learned positions.",
    measured="endpoint path between buttons with a quarter of the phase over 16 outputs; its distance to the straight segments",
    reproduce=reproduce,
    draw=draw,
)
