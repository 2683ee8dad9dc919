"""Memory and time of loading, building and solving on long chains (issue 32).

For each link count n: a URDF of n revolute joints about z with links of 1 mm along x (limits
[-pi/2, pi/2], an endpoint frame ``tip`` at the last link's end) and a task file on it (two
targets, "xy", within reach of the 1 mm * n chain), written to a temporary folder; then, in a
fresh Python process per size, under a hard address-space limit (``RLIMIT_AS``, ``--limit-gb``,
3 GB by default, so that no size can take the machine down), three phases in turn:

- load: :func:`robots.urdf.read_urdf` (urdfdom and Pinocchio: URDF -> ``pin.Model``);
- build: :func:`workbench.model.standard_tasks.load_task` on the task file (the URDF read again,
  the :class:`robots.Robot` and the task checked against it);
- solve: :func:`workbench.running.runner.run` of ``pseudoinverse`` on the task, seed 0 (the
  path ``workbench solve TASK pseudoinverse`` takes).

Per phase it reports the seconds, the peak of Python's own allocations (``tracemalloc``, reset
between phases, above what was allocated when the phase began; C++ allocations of Pinocchio or
CasADi are not traced) and the process's peak RSS after it (``resource.getrusage``,
``ru_maxrss``: the high-water mark so far, so it never falls).
A child killed by the limit, or refused, is reported with its last line of stderr.

    python benchmarks/long_chains.py [--sizes 10 100 1000 5000] [--limit-gb 3]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

LINK = 0.001
"""The length of every link, workspace units (metres)."""

CHILD = r"""
import json, resource, sys, time, tracemalloc
limit = int(sys.argv[3])
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
tracemalloc.start()
out = {}

def phase(name, work):
    tracemalloc.reset_peak()
    before = tracemalloc.get_traced_memory()[0]
    start = time.perf_counter()
    value = work()
    out[name] = {
        "seconds": time.perf_counter() - start,
        "python_peak_mb": (tracemalloc.get_traced_memory()[1] - before) / 1e6,
        "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
    print(json.dumps(out), flush=True)
    return value

out["start"] = {"rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
from robots.urdf import read_urdf
from workbench.interface.registry import make
from workbench.model.standard_tasks import load_task
from workbench.running.runner import run
out["imports"] = {"rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
phase("load", lambda: read_urdf(sys.argv[1]))
task = phase("build", lambda: load_task(sys.argv[2]))
result = phase("solve", lambda: run(make("pseudoinverse"), task, 0))
out["status"] = result.row()["status"]
print(json.dumps(out), flush=True)
"""


def chain_urdf(n: int, link: float = LINK) -> str:
    """A URDF of ``n`` revolute z joints ``j1``.. with links of ``link`` along x, tip frame ``tip``."""
    parts = ['<?xml version="1.0"?>', f'<robot name="chain-{n}">', '  <link name="base_link"/>']
    parent = "base_link"
    for k in range(1, n + 1):
        origin = 0.0 if k == 1 else link
        parts += [
            f'  <link name="l{k}"/>',
            f'  <joint name="j{k}" type="revolute"><parent link="{parent}"/><child link="l{k}"/>'
            f'<origin xyz="{origin!r} 0 0"/><axis xyz="0 0 1"/>'
            f'<limit lower="{-math.pi / 2!r}" upper="{math.pi / 2!r}" effort="1" velocity="1"/></joint>',
        ]
        parent = f"l{k}"
    parts += [
        '  <link name="tip"/>',
        f'  <joint name="tip_joint" type="fixed"><parent link="{parent}"/><child link="tip"/>'
        f'<origin xyz="{link!r} 0 0"/></joint>',
        "</robot>",
    ]
    return "\n".join(parts) + "\n"


def chain_task(n: int, urdf: str, link: float = LINK) -> str:
    """A task file on the chain ``urdf``: two targets at 0.6 and 0.5 of its reach, "xy"."""
    reach = n * link
    return (
        f'name = "chain-{n}"\n'
        f'plant = {{ urdf = "{urdf}", frames = ["tip"], coords = "xy" }}\n'
        "[[sequences]]\n"
        f"targets = [[{0.6 * reach!r}, {0.2 * reach!r}], [{0.5 * reach!r}, {-0.1 * reach!r}]]\n"
    )


def write_chain(folder: Path, n: int) -> tuple[Path, Path]:
    """The chain's URDF and task file, written into ``folder``; returns their paths."""
    urdf = folder / f"chain-{n}.urdf"
    urdf.write_text(chain_urdf(n))
    task = folder / f"chain-{n}.toml"
    task.write_text(chain_task(n, urdf.name))
    return urdf, task


def measure(n: int, limit_bytes: int, folder: Path) -> dict:
    """One size in a fresh process under ``limit_bytes`` of address space: its phases, or why
    it stopped (``error``: the child's last line of stderr and its exit status)."""
    urdf, task = write_chain(folder, n)
    child = subprocess.run(
        [sys.executable, "-c", CHILD, str(urdf), str(task), str(limit_bytes)],
        capture_output=True,
        text=True,
        cwd=folder,
        env={"OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin", **_pythonpath()},
    )
    lines = child.stdout.strip().splitlines()
    out = json.loads(lines[-1]) if lines else {}
    if child.returncode != 0:
        last = (child.stderr.strip().splitlines() or ["(no stderr)"])[-1]
        out["error"] = f"exit {child.returncode}: {last}"
    return out


def _pythonpath() -> dict[str, str]:
    import os

    root = str(Path(__file__).resolve().parent.parent)
    return {"PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}


def table(rows: list[tuple[int, dict]]) -> str:
    """The Markdown table of ``rows`` (link count, measurement)."""
    head = (
        "| links | load (s) | build (s) | solve (s) | RSS after load (MB) | after build | after solve |"
        " Python peak: load (MB) | build | solve | status |\n"
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n"
    )
    lines = []
    for n, out in rows:
        cells = [str(n)]
        for key in ("seconds", "rss_mb", "python_peak_mb"):
            fmt = "{:.3f}" if key == "seconds" else "{:.0f}" if key == "rss_mb" else "{:.1f}"
            cells += [fmt.format(out[p][key]) if p in out else "" for p in ("load", "build", "solve")]
        cells.append(out.get("error") or out.get("status", ""))
        lines.append("| " + " | ".join(cells) + " |")
    return head + "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000, 5000])
    parser.add_argument("--limit-gb", type=float, default=3.0, help="address-space limit per child, GB")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for n in args.sizes:
            rows.append((n, measure(n, int(args.limit_gb * 1e9), Path(folder))))
            print(f"{n}: {json.dumps(rows[-1][1])}", file=sys.stderr, flush=True)
    print(table(rows))


if __name__ == "__main__":
    main()
