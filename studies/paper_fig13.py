"""``paper-fig13``: interpolation by reparameterising the state trajectory.

The protocol (:func:`studies._protocol.protocol`): one network per seed learns ``cyclic-square``
under the paper's rule (:data:`~methods.sequential_network.params.PAPER`: steepest descent) at the
reproduction's one calibrated learning rate ``alpha`` (:data:`studies._protocol.CALIBRATION_RULE`,
fixed before any claim; not chosen for this study), up to the learner's 1500 trials. The paper's
"a network first learned the cyclic sequence of Figure 8" is the presupposition: a seed *learned*
if its ordinary recall (four outputs, the learned phase) performs the sequence within tolerance;
the claim is judged on those seeds only (below half of them, "not testable under this protocol").

Then the state oscillator's phase angle ``atan(xi / mu)`` is cut to a quarter, as the paper does
("modulated so as to change the phase angle by one-fourth"), its modulus ``r`` unchanged, and
the network runs 16 outputs for the 4-button cycle (the state "updated four times more
frequently"): the state advances a quarter of a learned step per output, so three outputs fall
between each pair of learned positions.

The learned positions are the endpoints of the network's ordinary recall. Measured per seed: how
far every fourth output of the reparameterised run lies from its learned position, and for every
in-between output its distance to the straight segment joining its two learned positions and its
projection's fraction along it; it lies *between* them if that distance is at most
:data:`BETWEEN` of the segment's length and the projection falls on the segment. The claim is one
of typical behaviour ("the manipulator automatically interpolates", a consequence of "the
continuity of the mappings in the network"): the statistic is the median over the learned seeds.
Beside it (ablation): the modulus set to ``r^(1/4)`` as well, so that four quarter steps compose
to one learned step (``M^(1/4)``; with ``r`` unchanged the orbit decays four times as fast per
cycle). The sensitivity table (:func:`studies._paper.sensitivity`) re-learns on the first 5 seeds
at ``alpha / 3``, ``3 alpha`` and with momentum 0.9 (off-paper) and reads the same numbers.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from methods.sequential_network.params import SequentialNetworkParams
from studies._paper import QUICK_TRIALS, learn, sensitivity, setting_params, shown_seed
from studies._protocol import calibrate, protocol
from workbench.model.standard_tasks import load_task
from workbench.paper.reproduction import Finding, Learned, Measure, PaperStudy, Reading, Rule
from workbench.reports.figures import save_figure
from workbench.reports.plotting import draw_sequence

TRIALS = SequentialNetworkParams().trials
"""The trial cap at full size: the learner's default, 1500 (:data:`~studies._paper.QUICK_TRIALS` at reduced size)."""
SPLIT = 4  # outputs per learned step
BETWEEN = 0.25
"""An in-between endpoint lies between its two learned positions if its distance to the segment
joining them is at most this fraction of the segment's length (0.1 workspace units for the
square's side of 0.4) and its projection falls on the segment."""
SHARE = 0.9
"""The share of in-between endpoints that must lie between their learned positions."""

LEARNED = "the sequence performed in ordinary recall within tolerance (the learned positions)"
"""What a seed must have learned before the claim is judged on it (the paper's "a network first
learned the cyclic sequence of Figure 8")."""
VARIANTS = ("phase / 4", "phase / 4, r^(1/4)")
"""The reparameterisations: the first is the paper's (the phase alone), the reading's."""


def _judge(numbers, between: float, share: float, every_seed: bool = False) -> str:
    """``supported`` if the share of in-between endpoints lying within ``between`` x the segment's
    length of it (the median over the learned seeds, or the least with ``every_seed``) is at least ``share``
    and every fourth output lies within ``between`` x the side of its learned position (median
    over the learned seeds of the largest distance); ``partly supported`` if the in-between endpoints are
    between but the learned positions are not kept, or if at least half are between; else
    ``not supported``."""
    tag = f"{between:g}"
    interpolated = numbers[f"{'least' if every_seed else 'median'} share between at {tag}"]
    kept = numbers["median largest distance to the learned positions / side"] <= between
    if interpolated >= share and kept:
        return "supported"
    return "partly supported" if interpolated >= 0.5 else "not supported"


RULE = Rule(
    reading=Reading(
        "a claim of typical behaviour ('the manipulator automatically interpolates'), judged on the seeds that "
        "learned cyclic-square under the protocol (performed in ordinary recall): on the paper's "
        "reparameterisation (phase / 4, r unchanged, 16 outputs), supported if in the median learned seed "
        f">= {SHARE:.0%} of the in-between endpoints lie between "
        f"their two learned positions (distance to the segment joining them <= {BETWEEN} x its length, i.e. "
        f"0.1 for the side 0.4, projection on the segment) and every fourth output lies within {BETWEEN} x the "
        "side of its learned position (median over the learned seeds of the largest distance); partly supported if the "
        "in-between endpoints are between but the learned positions are not kept, or if >= 50% are between; "
        "otherwise not supported",
        lambda n: _judge(n, BETWEEN, SHARE),
    ),
    stricter=Reading(
        f"as the reading with 0.1 x the length (0.04) in place of {BETWEEN} x, and >= {SHARE:.0%} in every "
        "learned seed (the least over them)",
        lambda n: _judge(n, 0.1, SHARE, every_seed=True),
    ),
    looser=Reading(
        "as the reading with 0.5 x the length (0.2: nearer its own segment than the square's centre) "
        "and >= 75% between",
        lambda n: _judge(n, 0.5, 0.75),
    ),
)
THRESHOLDS = (0.1, BETWEEN, 0.5)
"""The fractions of the segment's length the three readings count as between."""


def segment_offsets(points: np.ndarray, learned: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For in-between endpoint ``k`` of ``points`` (16, 2; not a multiple of :data:`SPLIT`): its
    distance to the segment from learned position ``k // SPLIT`` to the next (cyclic), its
    projection's fraction along it, and the segment's length."""
    distances, fractions, lengths = [], [], []
    for k, point in enumerate(points):
        if k % SPLIT == 0:
            continue
        a, b = learned[k // SPLIT], learned[(k // SPLIT + 1) % len(learned)]
        t = float(np.dot(point - a, b - a) / np.dot(b - a, b - a))
        distances.append(float(np.linalg.norm(point - (a + np.clip(t, 0, 1) * (b - a)))))
        fractions.append(t)
        lengths.append(float(np.linalg.norm(b - a)))
    return np.array(distances), np.array(fractions), np.array(lengths)


def _variant(method, task, variant: str) -> np.ndarray:
    """The learned networks' 16 outputs (B, 16, dof) with the phase cut to a quarter, and the
    modulus to its fourth root too for ``phase / 4, r^(1/4)``."""
    dynamics = method.learned_.net.dynamics
    phase, radius = math.atan2(dynamics.xi, dynamics.mu), math.hypot(dynamics.mu, dynamics.xi)
    return method.recall(
        task,
        n_steps=SPLIT * len(task.sequences[0]),
        phase=phase / SPLIT,
        radius=radius ** (1 / SPLIT) if "r^" in variant else None,
    )[0]


def _rows(task, seeds, metrics, learned_x, xs, side: float) -> pd.DataFrame:
    """Per seed: whether the ordinary recall is satisfied, the largest distance of every fourth
    output to its learned position (and over ``side``), and per threshold of
    :data:`THRESHOLDS` the share of in-between endpoints between their learned positions."""
    rows = []
    for seed, metric, x_learned, x in zip(seeds, metrics, learned_x, xs):
        learned, points = task.plant.fk(x_learned), task.plant.fk(x)
        kept = float(np.linalg.norm(points[::SPLIT] - learned, axis=1).max())
        distance, fraction, length = segment_offsets(points, learned)
        on = (fraction >= 0) & (fraction <= 1)
        rows.append(
            {
                "seed": seed,
                "learned_satisfied": metric.satisfied,
                "largest_distance_to_learned": kept,
                "largest_distance_to_learned_over_side": kept / side,
                "max_segment_distance": distance.max(),
                "mean_segment_distance": distance.mean(),
                **{f"share_between_{f:g}": float(np.mean(on & (distance <= f * length))) for f in THRESHOLDS},
            }
        )
    return pd.DataFrame(rows)


def _numbers(rows: pd.DataFrame) -> dict[str, float]:
    """What the rule reads of one variant's table, over its learned seeds (NaN if none learned)."""
    rows = rows[rows.learned_satisfied.astype(bool)]
    if rows.empty:
        return {
            "median largest distance to the learned positions / side": float("nan"),
            **{f"{s} share between at {f:g}": float("nan") for s in ("median", "least") for f in THRESHOLDS},
        }
    return {
        "median largest distance to the learned positions / side": float(
            rows.largest_distance_to_learned_over_side.median()
        ),
        **{f"median share between at {f:g}": float(rows[f"share_between_{f:g}"].median()) for f in THRESHOLDS},
        **{f"least share between at {f:g}": float(rows[f"share_between_{f:g}"].min()) for f in THRESHOLDS},
    }


def _learn(task, seeds: list[int], quick: bool, overrides: dict, side: float):
    """Learn ``task`` under ``overrides`` and reparameterise the networks: per variant of
    :data:`VARIANTS`, the per-seed table (:func:`_rows`) and the (learned, reparameterised) postures."""
    method, _, metrics = learn(task, seeds, quick, **overrides)
    learned_x = method.recall(task)[0]
    tables, outputs = {}, {}
    for variant in VARIANTS:
        xs = _variant(method, task, variant)
        tables[variant] = _rows(task, seeds, metrics, learned_x, xs, side)
        outputs[variant] = (learned_x, xs)
    return tables, outputs


def _figure(numbers) -> str:
    """The key figure in words: the median learned seed's share of in-between endpoints between."""
    share = numbers[f"median share between at {BETWEEN:g}"]
    return "no seed learned" if np.isnan(share) else f"median {share:.0%} of in-between endpoints between"


def _measured(tables: dict[str, pd.DataFrame]) -> tuple[dict[str, float], float, str]:
    """The sensitivity triple of one learning rule's run: the rule's numbers on the learned seeds,
    the share learned and the key figure."""
    rows = tables[VARIANTS[0]]
    numbers = _numbers(rows)
    return numbers, float(rows.learned_satisfied.mean()), _figure(numbers)


def reproduce(seeds: list[int], quick: bool) -> Finding:
    task = load_task("cyclic-square")
    buttons = np.array([step.target for step in task.sequences[0].steps])
    side = float(np.linalg.norm(buttons[1] - buttons[0]))
    tables, outputs = _learn(task, seeds, quick, protocol(), side)
    rows = tables[VARIANTS[0]]
    learned = rows.learned_satisfied.astype(bool)
    numbers = _numbers(rows)
    variants = sensitivity(
        lambda overrides, few: _measured(_learn(task, few, quick, overrides, side)[0]), _measured(tables), seeds
    )
    ablations = pd.DataFrame(
        [
            {
                "networks": "protocol",
                "reparameterisation": variant,
                "seeds_learned": int(learned.sum()),
                "median_largest_distance_to_learned": float(t.largest_distance_to_learned[learned].median()),
                "median_max_segment_distance": float(t.max_segment_distance[learned].median()),
                **{
                    f"median_share_between_{f:g}_of_segment": float(t[f"share_between_{f:g}"][learned].median())
                    for f in THRESHOLDS
                },
                "verdict_of_the_reading": _judge(_numbers(t), BETWEEN, SHARE),
            }
            for variant, t in tables.items()
        ]
    )
    on = rows[learned]
    measures = [
        Measure.share("ordinary recall satisfied (the learned positions)", rows.learned_satisfied),
        Measure.of(
            "largest distance of every 4th output to its learned position (learned seeds)",
            on.largest_distance_to_learned,
        ),
        Measure.of(
            "largest distance of an in-between endpoint to its segment (learned seeds)", on.max_segment_distance
        ),
        Measure.of(
            "mean distance of the in-between endpoints to their segments (learned seeds)", on.mean_segment_distance
        ),
        Measure.of(
            f"share of in-between endpoints between their learned positions ({BETWEEN} x the segment; learned seeds)",
            on[f"share_between_{BETWEEN:g}"],
        ),
    ]
    n, k_learned = len(seeds), int(learned.sum())
    share, kept = numbers[f"median share between at {BETWEEN:g}"], float(on.largest_distance_to_learned.median())
    radius = ablations.set_index("reparameterisation").loc[VARIANTS[1]]
    verdict = (
        f"{k_learned} of {n} networks learned cyclic-square under the protocol (alpha = {calibrate().alpha:g}; "
        f"performed in ordinary recall within tolerance). On those, with the phase cut to a quarter and r "
        f"unchanged, {share:.0%} of the in-between endpoints lie between their two learned positions (median "
        f"over the learned seeds; within {BETWEEN} x the segment, {BETWEEN * side:g} for the side {side:g}), at "
        f"most {on.max_segment_distance.median():.3f} from the segment; but every fourth output lies "
        f"{kept:.3f} from its learned position (median of the largest distance; {kept / side:.2f} x the side). "
        f"With r^(1/4) too: {radius[f'median_share_between_{BETWEEN:g}_of_segment']:.0%} between (within "
        f"{BETWEEN} x the segment), learned positions within "
        f"{radius.median_largest_distance_to_learned:.3f}."
    )
    headline = (
        f"{k_learned}/{n} learned; phase / 4: {share:.0%} of in-between endpoints between, every 4th output "
        f"{kept:.3f} off; r^(1/4): {radius[f'median_share_between_{BETWEEN:g}_of_segment']:.0%} between"
    )
    pool = rows.max_segment_distance.where(learned) if learned.any() else rows.max_segment_distance
    k, which = shown_seed(pool, seeds, "the largest distance to a segment (learned seeds)")
    data = {
        "which": np.array(which),
        **{
            f"{name}_{kind}": np.asarray(outputs[variant][i][k])
            for name, variant in zip(("phase", "radius"), VARIANTS)
            for i, kind in enumerate(("learned", "postures"))
        },
    }
    return Finding(
        measures,
        verdict,
        headline,
        rows,
        data,
        numbers=numbers,
        ablations=ablations,
        params=setting_params(protocol()),
        learned=Learned.of(LEARNED, learned, f"{QUICK_TRIALS if quick else TRIALS} trials"),
        variants=variants,
        protocol=calibrate().record(),
    )


def draw(data: dict[str, np.ndarray], figures: Path) -> list[Path]:
    """Figure 13 for the seed ``which`` names, one row per reparameterisation (``phase_*``: the
    phase alone; ``radius_*``: with r^(1/4)): the arm at every output (``*_postures``, 16 x
    dof) and its endpoint path against the learned positions (``*_learned``, the ordinary
    recall's 4 postures) and the straight segments joining them."""
    task, which = load_task("cyclic-square"), data["which"]
    buttons = np.array([step.target for step in task.sequences[0].steps])
    figure = Figure(figsize=(9, 8.4), layout="constrained")
    for (left, right), name, variant in zip(figure.subplots(2, 2), ("phase", "radius"), VARIANTS):
        x, learned = data[f"{name}_postures"], task.plant.fk(data[f"{name}_learned"])
        draw_sequence(left, task, task.sequences[0], x, f"16 outputs, {variant}")
        points = task.plant.fk(x)
        loop = np.vstack([learned, learned[:1]])
        right.plot(loop[:, 0], loop[:, 1], ":", color="0.5", label="segments joining the learned positions")
        path = np.vstack([points, points[:1]])
        right.plot(path[:, 0], path[:, 1], "-", color="tab:blue", label="endpoint path")
        between = np.delete(points, slice(None, None, SPLIT), 0)
        right.plot(between[:, 0], between[:, 1], "o", color="tab:blue", ms=4, label="in-between outputs")
        right.plot(points[::SPLIT, 0], points[::SPLIT, 1], "s", color="navy", ms=6, label="every 4th output")
        right.plot(learned[:, 0], learned[:, 1], "D", mfc="none", mec="darkorange", ms=8, label="learned positions")
        right.plot(buttons[:, 0], buttons[:, 1], "o", mfc="none", mec="crimson", ms=12, mew=1.5, label="buttons")
        right.set_aspect("equal")
        right.grid(alpha=0.3)
        right.legend(fontsize=6)
        right.set_xlabel("x (workspace units)", fontsize=8)
        right.set_ylabel("y (workspace units)", fontsize=8)
        right.set_title(f"{variant}: endpoint path against the learned positions", fontsize=9)
    figure.suptitle(f"Figure 13: performance when the state trajectory is reparameterised\n({which})", fontsize=10)
    return save_figure(figure, figures / "fig13_interpolation")


STUDY = PaperStudy(
    name="paper-fig13",
    figure="Fig. 13",
    claim="a network first learned the cyclic sequence of Figure 8. Then the weights mu and xi were modulated "
    "so as to change the phase angle by one-fourth. Also, the state units were updated four times more "
    "frequently than the remainder of the network. The resulting trajectory is shown in Figure 13, where it "
    "can be seen that the manipulator automatically interpolates between the learned positions.",
    short_claim="A quarter phase step makes the arm interpolate between learned positions.",
    measured="with a quarter of the phase over 16 outputs, r unchanged: the in-between endpoints' distance to the "
    "segments joining the learned positions, and the learned positions kept",
    reproduce=reproduce,
    draw=draw,
    ablations=("the modulus r^(1/4) as well as the phase / 4",),
    kind="typical",
    rule=RULE,
)
