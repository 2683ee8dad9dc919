"""Writing a file so that no reader ever sees half of it, whatever happens to the process.

Every file the workbench writes for a reader (the CSV exports, ``summary.md``, figures, a paper
study's ``finding.json`` and ``figure_data.npz``) is written through :func:`atomic_path`: into a
temporary file beside the target, flushed to disk, then renamed over the target. A rename within a
folder is atomic, so the target is the old file or the new one, never a truncated mix; a process
killed in the middle leaves only a hidden temporary file (``.NAME.XXXX.tmp``), which
:func:`remove_stale_temporaries` clears (the store does, for its exports).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

TEMPORARY_SUFFIX = ".tmp"


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path to write ``path``'s new content to; on leaving the block without an
    exception it is flushed to disk and renamed to ``path``, otherwise removed.

    The temporary name ends in ``.tmp``, so a writer that infers the format from the suffix
    (matplotlib's ``savefig``) must be told it (``format="png"``). An :class:`OSError` while
    writing (a full disk, a read-only folder) names ``path``, not the temporary file
    (:func:`_naming_target`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with _naming_target(path):
        descriptor, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TEMPORARY_SUFFIX)
    os.close(descriptor)
    temporary = Path(name)
    try:
        with _naming_target(path):
            yield temporary
            with open(temporary, "rb+") as handle:
                os.fsync(handle.fileno())
            os.chmod(temporary, 0o644)  # mkstemp makes it private; the target is an ordinary file
            os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


@contextmanager
def _naming_target(path: Path) -> Iterator[None]:
    """Re-raise an :class:`OSError` that names no file, or the temporary file of ``path``
    (``.NAME.XXXX.tmp``), as the same error naming ``path``: what the user asked to write."""
    try:
        yield
    except OSError as error:
        if error.errno is None or not (error.filename is None or _is_temporary(error.filename, path)):
            raise
        raise OSError(error.errno, error.strerror or os.strerror(error.errno), str(path)) from error


def _is_temporary(name: object, path: Path) -> bool:
    """Whether file ``name`` is one of :func:`atomic_path`'s temporary files for ``path``."""
    base = Path(str(name)).name
    return base.startswith(f".{path.name}.") and base.endswith(TEMPORARY_SUFFIX)


def write_text(path: str | Path, text: str) -> Path:
    """Replace ``path`` by ``text`` (UTF-8, newlines as given) atomically; the path."""
    with atomic_path(path) as temporary:
        with open(temporary, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
    return Path(path)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Replace ``path`` by ``data`` atomically; the path."""
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)
    return Path(path)


def target_problem(path: str | Path) -> str:
    """Why no file can be written at ``path``, or ``""``, said of the path (a caller puts it
    first): it is a folder, its folder does not exist (or is not a folder), or that folder cannot
    be written (read-only, no permission)."""
    path = Path(path)
    if path.is_dir():
        return "is a folder, not a file name"
    folder = path.parent
    if not folder.exists():
        return f"its folder {str(folder)!r} does not exist"
    if not folder.is_dir():
        return f"{str(folder)!r} is not a folder"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"its folder {str(folder)!r} cannot be written (read-only, or no permission)"
    return ""


def remove_stale_temporaries(folder: str | Path, names: Iterable[str]) -> list[Path]:
    """Remove the temporary files a killed writer of ``folder / name`` (for each of ``names``)
    left behind; the paths removed. Call it only while no other process writes those files."""
    stale = sorted(path for name in names for path in Path(folder).glob(f".{name}.*{TEMPORARY_SUFFIX}"))
    for path in stale:
        path.unlink(missing_ok=True)
    return stale


def save_figure_file(figure, path: str | Path, **options) -> Path:
    """``figure.savefig`` to ``path`` atomically, in the format its suffix names (``.png``,
    ``.svg``, ``.pdf``); ``options`` go to ``savefig``."""
    path = Path(path)
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format=path.suffix.lstrip(".").lower(), **options)
    return path
