"""Where study files are: the shipped ones by name, paths relative to a study file, and the
reading of one file (UTF-8 TOML, bounded in size and nesting)."""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path
from typing import Any

from finemotion._validation import short
from finemotion.errors import ConfigError
from finemotion.studies.values import MAX_DEPTH, MAX_FILE_BYTES, check_structure, fail

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["find_scenario_file", "list_studies", "read_toml", "resolve_path"]


def resolve_path(path: str, source: Path | None) -> Path:
    """``path`` relative to the study file ``source`` (absolute paths unchanged)."""
    p = Path(path).expanduser()
    if not p.is_absolute() and source is not None:
        p = source.parent / p
    return p


def _shipped(folder: str) -> dict[str, Path]:
    directory = resources.files("finemotion") / folder
    with resources.as_file(directory) as path:
        return {p.stem: p for p in sorted(Path(path).glob("*.toml"))}


def list_studies(kind: str | None = None) -> dict[str, Path]:
    """The study files shipped with finemotion, by name.

    Args:
        kind: ``"scenario"`` (``finemotion/scenarios``), ``"campaign"``
            (``finemotion/campaigns``) or ``None`` for both.
    """
    if kind not in (None, "scenario", "campaign"):
        raise ConfigError(
            f"kind must be 'scenario', 'campaign' or None, got {short(kind)}",
            name="kind",
            value=kind,
        )
    found: dict[str, Path] = {}
    if kind in (None, "scenario"):
        found.update(_shipped("scenarios"))
    if kind in (None, "campaign"):
        found.update(_shipped("campaigns"))
    return found


def find_scenario_file(name: Any, base: Path | None, where: str) -> Path:
    """A study's base scenario: a shipped scenario's name, or a file relative to ``base``.

    Raises:
        ConfigError: neither, listing the shipped scenarios.
    """
    shipped = list_studies("scenario")
    if isinstance(name, str) and name in shipped:
        return shipped[name]
    if isinstance(name, str) and name and "\0" not in name:
        path = resolve_path(name, base if base is not None else Path.cwd() / "study.toml")
        if path.is_file():
            return path
    raise fail(
        where,
        f"scenario {short(name)} is neither a shipped scenario ({', '.join(shipped)}) nor a file",
        "scenario",
        name,
    )


def read_toml(path: Path) -> dict[str, Any]:
    """One study file's content.

    Raises:
        ConfigError: too large, unreadable, not UTF-8, not TOML, or nested too deep.
    """
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ConfigError(
                f"{path}: {size:,} bytes; a study file is at most {MAX_FILE_BYTES:,}",
                name="path",
                value=str(path),
            )
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte {e.start}: {e.object[e.start : e.start + 1]!r}); "
            "study files are UTF-8 TOML",
            name="path",
            value=str(path),
        ) from e
    except OSError as e:
        raise ConfigError(f"{path}: cannot be read: {e}", name="path", value=str(path)) from e
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}", name="path", value=str(path)) from e
    except RecursionError as e:  # tomllib recurses into nested arrays and inline tables
        raise ConfigError(
            f"{path}: arrays or inline tables nested too deep to read (at most {MAX_DEPTH})",
            name="path",
            value=str(path),
        ) from e
    check_structure(data, str(path))
    return data
