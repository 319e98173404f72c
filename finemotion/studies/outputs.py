"""The output folder of a command: checked before any work, written file by file.

Every command that writes results checks its folder first
([`output_folder`][finemotion.studies.output_folder]): it
must be a folder that exists or can be made, and that can be written to. Files are written
as soon as they exist, each atomically (a temporary file renamed into place), so that a
later failure loses nothing already computed and never leaves half a file. JSON is
strict: what was not measured is ``null``, never ``NaN``. An output that needs an
optional extra is skipped with one logged line saying how to get it.
"""

from __future__ import annotations

import logging
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from finemotion._strict_json import dumps
from finemotion.errors import ConfigError

__all__ = ["output_folder", "skip", "write_figure", "write_json", "write_text"]

log = logging.getLogger("finemotion.studies")


def output_folder(path: str | os.PathLike[str]) -> Path:
    """``path`` as an output folder: made if missing, checked to be writable.

    Raises:
        ConfigError: ``path`` is a file, cannot be made, or cannot be written to.
    """
    folder = Path(path).expanduser()
    if folder.exists() and not folder.is_dir():
        raise ConfigError(
            f"--out {str(path)!r} is a file, not a folder: give a folder for the results",
            name="out",
            value=str(path),
        )
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as e:
        raise ConfigError(
            f"--out {str(path)!r} cannot be written to ({e.strerror or e}): give a folder "
            "you can write to",
            name="out",
            value=str(path),
        ) from e
    return folder


def _temporary(path: Path) -> Path:
    """A temporary name beside ``path`` (the file is created with the umask's mode)."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (a temporary file renamed into place)."""
    temporary = _temporary(path)
    try:
        temporary.write_text(text, encoding="utf-8")
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path


def write_json(path: Path, value: Any) -> Path:
    """Write ``value`` as strict JSON (``null`` for NaN) to ``path`` atomically."""
    return write_text(path, dumps(value, indent=2) + "\n")


def skip(name: str, why: str) -> None:
    """Say, in one line, that the output ``name`` was skipped and how to get it."""
    log.warning("skipped %s: %s", name, why)


def write_figure(folder: Path, name: str, draw: Callable[[Any], Any], *, dpi: int = 110) -> str:
    """Draw a figure with ``draw(plt)`` (which returns the figure) and save it as ``name``.

    A figure without a layout engine of its own is laid out with ``tight_layout``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = draw(plt)
    target = folder / name
    temporary = _temporary(target)
    try:
        if fig.get_layout_engine() is None:
            fig.tight_layout()
        fig.savefig(temporary, dpi=dpi, format="png")
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)
    return name
