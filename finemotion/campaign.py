"""Robustness campaigns: one scenario under thousands of drawn conditions, here or on Dask.

A campaign is a base scenario (a scenario file, :mod:`finemotion.scenario`), fixed changes
to it (``[set]``), distributions over what varies (``[vary]``), the controllers to compare
(``[controllers]``) and a number of samples. Condition ``i`` is drawn from
``numpy.random.default_rng([seed, i])``, so a campaign is the same table whatever runs it,
in whatever order.

Every task is a small plain description (the scenario's values, the condition, the
controller); the worker rebuilds the robot and plans the task itself (cached per process),
never receiving a pickled model. A condition's controllers are submitted together, one
future per condition. A task that raises or diverges is a row with its status and
message. Rows are appended to ``rows.jsonl`` in the output directory as they arrive, and a
rerun skips the rows already there, so an interrupted campaign resumes where it stopped.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import copy
import json
import math
import multiprocessing
import os
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from finemotion.errors import ConfigError, FinemotionError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "DISTRIBUTIONS",
    "EXECUTORS",
    "PUSH_KEYS",
    "ROW_COLUMNS",
    "Campaign",
    "CampaignResult",
    "list_campaigns",
    "load_campaign",
    "parse_campaign",
    "run_campaign",
    "run_task",
    "run_tasks",
    "wilson_interval",
]

DISTRIBUTIONS = ("uniform", "normal", "choice", "direction")
"""The distributions of a ``[vary]`` entry."""

EXECUTORS = ("local", "dask")
"""The named executors; an address ``tcp://host:port`` / ``tls://host:port`` or any
``concurrent.futures.Executor`` is also accepted."""

PUSH_KEYS = ("push.magnitude", "push.direction", "push.duration")
"""Derived keys: ``truth.push = magnitude * direction`` [N] and
``truth.push_end = truth.push_start + duration`` [s]."""

ROW_COLUMNS = (
    "condition",
    "controller",
    "status",
    "message",
    "success",
    "contact",
    "first_contact_s",
    "max_penetration_m",
    "band_error_m",
    "final_tracking_error_m",
    "rms_torque_Nm",
    "max_contact_force_N",
)
"""The outcome columns of a campaign table; the condition's parameters follow, one column
per drawn value (``truth.link_scales[1]``, ...)."""

_JOURNAL = "rows.jsonl"

_QUIET_WORKERS = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "5s",
}
"""Dask settings of the ``"dask"`` executor's cluster: a worker's statistical profiler and
its fast monitors share the GIL with the task and slow a CPU-bound simulation by up to half
(measured on the paper task); campaigns need neither."""


# ---------------------------------------------------------------------- the description


@dataclass(frozen=True)
class _Distribution:
    key: str
    kind: str
    params: Any
    size: int | str | None

    def draw(self, rng: np.random.Generator, links: int) -> Any:
        size = links if self.size == "links" else self.size
        if self.kind in ("uniform", "normal"):
            a, b = self.params
            count = 1 if size is None else int(size)
            draw = rng.uniform if self.kind == "uniform" else rng.normal
            value = [float(x) for x in draw(a, b, count)]
            return value[0] if size is None else value
        if self.kind == "choice":
            return copy.deepcopy(self.params[int(rng.integers(len(self.params)))])
        if self.params == "sphere":
            u = rng.standard_normal(3)
            return (u / np.linalg.norm(u)).tolist()
        a, b = (np.asarray(v, dtype=float) for v in self.params)
        angle = rng.uniform(0.0, 2.0 * math.pi)
        return (math.cos(angle) * a + math.sin(angle) * b).tolist()


@dataclass(frozen=True)
class Campaign:
    """A validated campaign (build one with :func:`load_campaign` or :func:`parse_campaign`).

    Attributes:
        name: the campaign's name.
        scenario: the base scenario as a plain mapping (the TOML), with ``[set]`` applied.
        controllers: run name -> ``{"controller": kind, "set": {dotted key: value}}``.
        vary: dotted key -> its distribution (a plain mapping, as in the file).
        samples: the number of conditions.
        seed: condition ``i`` is drawn from ``default_rng([seed, i])``.
        settle_time: the band error is measured from this time on [s].
        source: the base scenario file (relative URDF paths resolve from it).
        description: free text.
        links: the arm's moving bodies (the size of ``size = "links"`` draws).
    """

    name: str
    scenario: dict[str, Any]
    controllers: dict[str, dict[str, Any]]
    vary: dict[str, dict[str, Any]]
    samples: int
    seed: int = 0
    settle_time: float = 0.5
    source: str | None = None
    description: str = ""
    links: int = 1
    _distributions: tuple[_Distribution, ...] = field(default=(), repr=False, compare=False)

    def with_samples(self, samples: int) -> Campaign:
        """The same campaign with another number of conditions (the first ones are equal)."""
        if not (isinstance(samples, int) and samples >= 1):
            raise ConfigError(f"samples must be an integer >= 1, got {samples!r}", name="samples")
        return replace(self, samples=samples)

    def condition(self, index: int) -> dict[str, Any]:
        """The drawn values of condition ``index``, dotted key -> value."""
        rng = np.random.default_rng([self.seed, index])
        return {d.key: d.draw(rng, self.links) for d in self._distributions}

    def tasks(self) -> list[dict[str, Any]]:
        """Every (condition, controller) task as a plain description, condition-major."""
        return [
            {
                "campaign": self.name,
                "condition": index,
                "controller": name,
                "spec": spec,
                "values": self.condition(index),
                "scenario": self.scenario,
                "source": self.source,
                "settle_time": self.settle_time,
            }
            for index in range(self.samples)
            for name, spec in self.controllers.items()
        ]


def _fail(where: str, message: str, key: str, value: Any = None) -> ConfigError:
    return ConfigError(f"{where}: {message}", name=key, value=value)


def _parse_distribution(where: str, key: str, spec: Any) -> _Distribution:
    if not isinstance(spec, dict):
        raise _fail(
            where,
            f"[vary] '{key}' must be a table such as {{ uniform = [0.7, 1.3] }}, got {spec!r}",
            key,
            spec,
        )
    kinds = [k for k in spec if k in DISTRIBUTIONS]
    unknown = [k for k in spec if k not in (*DISTRIBUTIONS, "size")]
    if len(kinds) != 1 or unknown:
        raise _fail(
            where,
            f"[vary] '{key}' needs exactly one of {', '.join(DISTRIBUTIONS)} (and optionally "
            f"'size'), got {sorted(spec)}",
            key,
            spec,
        )
    kind = kinds[0]
    params = spec[kind]
    size = spec.get("size")
    if size is not None and not (size == "links" or (isinstance(size, int) and size >= 1)):
        raise _fail(where, f"[vary] '{key}' size must be 'links' or an integer >= 1", key, size)
    numbers = isinstance(params, list) and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in params
    )
    if kind == "uniform" and not (numbers and len(params) == 2 and params[0] <= params[1]):
        raise _fail(where, f"[vary] '{key}' uniform needs [low, high], got {params!r}", key)
    if kind == "normal" and not (numbers and len(params) == 2 and params[1] >= 0):
        raise _fail(where, f"[vary] '{key}' normal needs [mean, std >= 0], got {params!r}", key)
    if kind == "choice" and not (isinstance(params, list) and params):
        raise _fail(where, f"[vary] '{key}' choice needs a non-empty list, got {params!r}", key)
    if kind == "direction":
        planar = (
            isinstance(params, list)
            and len(params) == 2
            and all(isinstance(v, list) and len(v) == 3 for v in params)
        )
        if params != "sphere" and not planar:
            raise _fail(
                where,
                f"[vary] '{key}' direction needs \"sphere\" or two orthonormal vectors "
                f"[[ux, uy, uz], [vx, vy, vz]] spanning a plane, got {params!r}",
                key,
            )
        if planar:
            a, b = (np.asarray(v, dtype=float) for v in params)
            if not np.allclose([a @ a, b @ b, a @ b], [1.0, 1.0, 0.0], atol=1e-9):
                raise _fail(where, f"[vary] '{key}' direction vectors must be orthonormal", key)
    if kind in ("choice", "direction") and size is not None:
        raise _fail(where, f"[vary] '{key}' {kind} takes no 'size'", key, size)
    return _Distribution(key, kind, params, size)


def _set_dotted(scenario: dict[str, Any], key: str, value: Any) -> None:
    section, _, name = key.rpartition(".")
    if section:
        scenario.setdefault(section, {})[name] = value
    else:
        scenario[name] = value


def _condition_scenario(
    base: Mapping[str, Any], changes: Mapping[str, Any], values: Mapping[str, Any]
) -> dict[str, Any]:
    """The base scenario with a controller's changes and a condition's values applied."""
    scenario = copy.deepcopy(dict(base))
    for key, value in {**changes, **values}.items():
        if key not in PUSH_KEYS:
            _set_dotted(scenario, key, value)
    merged = {**changes, **values}
    if "push.magnitude" in merged:
        truth = scenario.setdefault("truth", {})
        direction = np.asarray(merged.get("push.direction", [1.0, 0.0, 0.0]), dtype=float)
        direction = direction / np.linalg.norm(direction)
        truth["push"] = (float(merged["push.magnitude"]) * direction).tolist()
        start = float(truth.get("push_start", 1.0))
        truth["push_end"] = start + float(merged.get("push.duration", 0.5))
    return scenario


def parse_campaign(
    data: Mapping[str, Any], *, source: str | os.PathLike[str] | None = None
) -> Campaign:
    """Validate a campaign given as a mapping (the parsed TOML).

    Args:
        data: the campaign; ``scenario`` names a shipped scenario or a file (relative to
            ``source``).
        source: the campaign file, for relative paths and messages.

    Raises:
        ConfigError: the first problem found, naming the key, the value and what is allowed.
    """
    from finemotion.scenario import CONTROLLER_NAMES, build_robot, list_scenarios, parse_scenario

    where = str(source or "campaign")
    allowed = {"name", "description", "scenario", "samples", "seed", "settle_time"}
    allowed_sections = {"set", "vary", "controllers"}
    for key, value in data.items():
        if isinstance(value, dict) and key not in allowed_sections:
            raise _fail(
                where, f"unknown section [{key}]; sections are {sorted(allowed_sections)}", key
            )
        if not isinstance(value, dict) and key not in allowed:
            raise _fail(
                where, f"unknown key '{key}'; allowed: {', '.join(sorted(allowed))}", key, value
            )
    for needed in ("name", "scenario", "samples"):
        if needed not in data:
            raise _fail(where, f"missing key '{needed}'", needed)
    samples = data["samples"]
    if not (isinstance(samples, int) and not isinstance(samples, bool) and samples >= 1):
        raise _fail(where, f"'samples' must be an integer >= 1, got {samples!r}", "samples")
    seed = data.get("seed", 0)
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        raise _fail(where, f"'seed' must be an integer >= 0, got {seed!r}", "seed")
    settle = data.get("settle_time", 0.5)
    if not (isinstance(settle, (int, float)) and settle >= 0):
        raise _fail(where, f"'settle_time' must be a number >= 0, got {settle!r}", "settle_time")
    name = data["scenario"]
    shipped = list_scenarios()
    base_dir = Path(source).parent if source is not None else Path.cwd()
    scenario_path = shipped.get(name) or (base_dir / str(name))
    if not scenario_path.is_file():
        raise _fail(
            where,
            f"scenario {name!r} is neither a shipped scenario ({', '.join(shipped)}) nor a file",
            "scenario",
            name,
        )
    scenario = tomllib.loads(scenario_path.read_text())
    for key, value in data.get("set", {}).items():
        _set_dotted(scenario, key, value)
    parsed = parse_scenario(scenario, source=f"{where} (scenario with [set])")
    links = build_robot(parsed.values, scenario_path).model.njoints - 1
    distributions = tuple(
        _parse_distribution(where, key, spec) for key, spec in data.get("vary", {}).items()
    )
    controllers = data.get("controllers")
    if not controllers:
        raise _fail(where, "needs a [controllers] table with at least one run", "controllers")
    specs: dict[str, dict[str, Any]] = {}
    for run, spec in controllers.items():
        if not isinstance(spec, dict) or spec.get("controller") not in CONTROLLER_NAMES:
            raise _fail(
                where,
                f"[controllers.{run}] needs controller = one of {', '.join(CONTROLLER_NAMES)}",
                "controller",
                spec,
            )
        extra = [k for k in spec if k not in ("controller", "set")]
        if extra:
            raise _fail(where, f"[controllers.{run}] unknown key '{extra[0]}'", extra[0])
        specs[run] = {"controller": spec["controller"], "set": dict(spec.get("set", {}))}
    campaign = Campaign(
        name=str(data["name"]),
        description=str(data.get("description", "")),
        scenario=scenario,
        controllers=specs,
        vary={d.key: dict(data["vary"][d.key]) for d in distributions},
        samples=samples,
        seed=seed,
        settle_time=float(settle),
        source=str(scenario_path.resolve()),
        links=links,
        _distributions=distributions,
    )
    # Every key that varies must be one the scenario knows: check with condition 0.
    for run, spec in specs.items():
        probe = _condition_scenario(scenario, spec["set"], campaign.condition(0))
        try:
            parse_scenario(probe, source=f"{where} (condition 0, {run})")
        except ConfigError as e:
            raise _fail(where, f"[vary]/[set] makes an invalid scenario: {e}", "vary") from e
    return campaign


def load_campaign(path: str | os.PathLike[str]) -> Campaign:
    """Read a campaign TOML file, or a shipped campaign by name (:func:`list_campaigns`).

    Raises:
        ConfigError: the file is missing, not TOML, or not a valid campaign.
    """
    shipped = list_campaigns()
    file = shipped.get(str(path)) or Path(path)
    if not file.is_file():
        raise ConfigError(
            f"campaign {str(path)!r} is neither a file nor a shipped campaign "
            f"({', '.join(shipped)})",
            name="path",
            value=str(path),
        )
    try:
        data = tomllib.loads(file.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{file}: not valid TOML: {e}", name="path", value=str(file)) from e
    return parse_campaign(data, source=file)


def list_campaigns() -> dict[str, Path]:
    """The campaigns shipped with finemotion, by name."""
    folder = resources.files("finemotion") / "campaigns"
    with resources.as_file(folder) as directory:
        return {p.stem: p for p in sorted(Path(directory).glob("*.toml"))}


# ---------------------------------------------------------------------- one task


def run_task(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one (condition, controller) task in this process: its row of the table.

    Never raises for the task's own failures: a scenario that cannot be built, a controller
    that raises, a run that diverges are rows with their status and message.
    """
    from finemotion.scenario import parse_scenario, run_built

    row: dict[str, Any] = {
        "condition": int(task["condition"]),
        "controller": str(task["controller"]),
        "status": "error",
        "message": "",
        "success": False,
        "contact": False,
        "first_contact_s": None,
        "max_penetration_m": math.nan,
        "band_error_m": math.nan,
        "final_tracking_error_m": math.nan,
        "rms_torque_Nm": math.nan,
        "max_contact_force_N": math.nan,
    }
    row.update(_parameter_columns(task["values"]))
    try:
        spec = task["spec"]
        raw = _condition_scenario(task["scenario"], spec["set"], task["values"])
        scenario = parse_scenario(raw, source=f"condition {task['condition']}")
        if task.get("source"):
            scenario = type(scenario)(values=scenario.values, source=Path(task["source"]))
        result = run_built(scenario, spec["controller"])
    except (FinemotionError, ValueError, ArithmeticError, np.linalg.LinAlgError) as e:
        row["message"] = f"{type(e).__name__}: {e}"
        return row
    settle = float(task["settle_time"])
    delta = result.delta
    contact = result.first_contact_time()
    band = result.max_band_error(after=settle)
    row.update(
        {
            "status": result.status,
            "message": result.message,
            "contact": contact is not None,
            "first_contact_s": contact,
            "max_penetration_m": result.max_penetration(),
            "band_error_m": band,
            "final_tracking_error_m": result.final_tracking_error(),
            "rms_torque_Nm": float(np.linalg.norm(result.rms_torque())),
            "max_contact_force_N": result.max_contact_force(),
        }
    )
    row["success"] = bool(result.completed and contact is None and band <= delta)
    return row


def run_tasks(tasks: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """:func:`run_task` on each of ``tasks``, in order (one condition's controllers)."""
    return [run_task(t) for t in tasks]


def _parameter_columns(values: Mapping[str, Any]) -> dict[str, Any]:
    columns: dict[str, Any] = {}
    for key, value in values.items():
        if isinstance(value, list):
            for i, x in enumerate(value):
                columns[f"{key}[{i}]"] = x if not isinstance(x, list) else json.dumps(x)
        else:
            columns[key] = value
    return columns


# ---------------------------------------------------------------------- executors


def _watch_parent(parent: int) -> None:
    """In a pool worker: exit as soon as the parent process is gone."""

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(0)
            time.sleep(0.5)

    threading.Thread(target=watch, daemon=True, name="finemotion-watch-parent").start()


@contextlib.contextmanager
def _executor(spec: Any, max_workers: int | None) -> Iterator[cf.Executor]:
    if isinstance(spec, cf.Executor):
        yield spec
        return
    workers = max(1, max_workers if max_workers is not None else (os.cpu_count() or 1))
    if spec == "local":
        pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_watch_parent,
            initargs=(os.getpid(),),
        )
        try:
            yield pool
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return
    if not isinstance(spec, str) or not (spec == "dask" or "://" in spec):
        raise ConfigError(
            f"executor must be one of {EXECUTORS}, an address tcp://host:port or "
            f"tls://host:port, or a concurrent.futures.Executor, got {spec!r}",
            name="executor",
            value=spec,
        )
    try:
        from distributed import Client, LocalCluster
    except ImportError as e:  # pragma: no cover - the dask extra is installed in CI
        raise FinemotionError(
            "Dask is needed for this executor: pip install 'finemotion[dask]'"
        ) from e
    if spec == "dask":
        import dask

        with (
            dask.config.set(_QUIET_WORKERS),
            tempfile.TemporaryDirectory(prefix="finemotion-dask-") as scratch,
            LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
                worker_dashboard_address=None,
                local_directory=scratch,
            ) as cluster,
            Client(cluster) as client,
        ):
            yield client.get_executor()
        return
    with Client(spec) as client:
        yield client.get_executor()


# ---------------------------------------------------------------------- running


def run_campaign(
    campaign: Campaign,
    *,
    executor: Any = "local",
    max_workers: int | None = None,
    progress: bool = True,
    out: str | os.PathLike[str] | None = None,
) -> CampaignResult:
    """Run every (condition, controller) task of ``campaign``; one code path for every executor.

    Args:
        campaign: what to run.
        executor: ``"local"`` (a spawn process pool on this machine, workers exit with the
            parent, no network port), ``"dask"`` (a Dask ``LocalCluster`` on 127.0.0.1 only,
            scratch space in a temporary directory removed afterwards), an address
            ``"tcp://host:port"`` / ``"tls://host:port"`` of an existing Dask scheduler
            (its workers need finemotion installed), or any ``concurrent.futures.Executor``,
            used as it is.
        max_workers: processes for ``"local"`` and ``"dask"`` (default: every core).
        progress: show a progress bar.
        out: a directory to journal the rows in (``rows.jsonl``) as they arrive; rows
            already there are not run again.

    Returns:
        A :class:`CampaignResult`, rows in (condition, controller) order.
    """
    tasks = campaign.tasks()
    journal = Path(out) / _JOURNAL if out is not None else None
    done: dict[tuple[int, str], dict[str, Any]] = {}
    if journal is not None:
        journal.parent.mkdir(parents=True, exist_ok=True)
        done = _read_journal(journal)
    wanted = {(t["condition"], t["controller"]) for t in tasks}
    rows = {k: r for k, r in done.items() if k in wanted}
    pending = [t for t in tasks if (t["condition"], t["controller"]) not in rows]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(tasks), initial=len(tasks) - len(pending), unit="run", desc="campaign")
    started = time.perf_counter()
    try:
        if pending:
            with _executor(executor, max_workers) as pool, _Appender(journal) as append:
                # One future per condition (its controllers run in one worker, one after
                # the other): a fifth of the scheduling, the same rows.
                batches: dict[int, list[dict[str, Any]]] = {}
                for t in pending:
                    batches.setdefault(t["condition"], []).append(t)
                futures = {pool.submit(run_tasks, b): b for b in batches.values()}
                for future in cf.as_completed(futures):
                    batch = futures[future]
                    error = future.exception()
                    if error is not None:
                        # The executor failed, not the task: not journaled, so a rerun retries.
                        done_rows = [_error_row(t, error) for t in batch]
                    else:
                        done_rows = future.result()
                        for row in done_rows:
                            append(row)
                    for row in done_rows:
                        rows[(row["condition"], row["controller"])] = row
                    if bar is not None:
                        bar.update(len(batch))
    finally:
        if bar is not None:
            bar.close()
    ordered = [rows[(t["condition"], t["controller"])] for t in tasks]
    return CampaignResult(campaign=campaign, rows=ordered, elapsed_s=time.perf_counter() - started)


def _error_row(task: Mapping[str, Any], error: BaseException) -> dict[str, Any]:
    """The row of a task whose executor failed (a worker died, the cluster went away)."""
    row: dict[str, Any] = dict.fromkeys(ROW_COLUMNS)
    row.update(
        condition=int(task["condition"]),
        controller=str(task["controller"]),
        status="error",
        message=f"executor: {type(error).__name__}: {error}",
        success=False,
        contact=False,
    )
    row.update(_parameter_columns(task["values"]))
    return row


class _Appender:
    """Appends rows to the journal, one JSON line each, flushed as it goes."""

    def __init__(self, path: Path | None) -> None:
        self.path = path
        self.file: Any = None

    def __enter__(self) -> _Appender:
        if self.path is not None:
            self.file = self.path.open("a", encoding="utf-8")
        return self

    def __call__(self, row: Mapping[str, Any]) -> None:
        if self.file is not None:
            self.file.write(json.dumps(row, allow_nan=True) + "\n")
            self.file.flush()

    def __exit__(self, *exc: object) -> None:
        if self.file is not None:
            self.file.close()


def _read_journal(path: Path) -> dict[tuple[int, str], dict[str, Any]]:
    rows: dict[tuple[int, str], dict[str, Any]] = {}
    if not path.is_file():
        return rows
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut by the interruption: its task runs again
        rows[(int(row["condition"]), str(row["controller"]))] = row
    return rows


# ---------------------------------------------------------------------- results


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % by default); ``(nan, nan)`` if n = 0."""
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass
class CampaignResult:
    """The rows of a campaign, one per condition x controller, and what they say.

    Attributes:
        campaign: the campaign that was run.
        rows: plain dicts, in (condition, controller) order (:data:`ROW_COLUMNS`, then the
            condition's parameters).
        elapsed_s: wall time of this run [s] (not part of the table).
    """

    campaign: Campaign
    rows: list[dict[str, Any]]
    elapsed_s: float = 0.0

    @property
    def table(self) -> Any:
        """The rows as a pandas DataFrame."""
        import pandas as pd

        frame = pd.DataFrame(self.rows)
        columns = [c for c in ROW_COLUMNS if c in frame] + [
            c for c in frame.columns if c not in ROW_COLUMNS
        ]
        return frame[columns]

    def success_rates(self) -> Any:
        """Per controller: runs, successes, rate and its 95 % Wilson interval (DataFrame)."""
        import pandas as pd

        out = []
        for name in self.campaign.controllers:
            mine = [r for r in self.rows if r["controller"] == name]
            wins = sum(bool(r["success"]) for r in mine)
            low, high = wilson_interval(wins, len(mine))
            out.append(
                {
                    "controller": name,
                    "runs": len(mine),
                    "successes": wins,
                    "rate": wins / len(mine) if mine else math.nan,
                    "wilson_low": low,
                    "wilson_high": high,
                    "contacts": sum(bool(r["contact"]) for r in mine),
                    "errors": sum(r["status"] in ("error", "failed") for r in mine),
                    "diverged": sum(r["status"] == "diverged" for r in mine),
                }
            )
        return pd.DataFrame(out)

    def save(
        self, out: str | os.PathLike[str], *, format: str = "parquet", figures: bool = True
    ) -> list[Path]:
        """Write the table (``results.parquet`` or ``results.csv``), ``report.md`` and figures.

        Returns:
            The paths written.
        """
        if format not in ("parquet", "csv"):
            raise ConfigError(
                f"format must be 'parquet' or 'csv', got {format!r}", name="format", value=format
            )
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        table = self.table
        path = out / f"results.{format}"
        if format == "parquet":
            table.to_parquet(path, index=False)
        else:
            table.to_csv(path, index=False)
        written = [path]
        names = _figures(self, out) if figures else []
        written += [out / n for n in names]
        report = out / "report.md"
        report.write_text(_report(self, path.name, names))
        written.append(report)
        return written


def _numeric_parameters(result: CampaignResult) -> list[str]:
    table = result.table
    columns = [c for c in table.columns if c not in ROW_COLUMNS]
    return [c for c in columns if table[c].dtype.kind in "fi" and table[c].nunique() > 1]


def _figures(result: CampaignResult, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from finemotion import plot

    written = []

    def save(fig: Any, name: str, dpi: int = 110) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=dpi)
        plt.close(fig)
        written.append(name)

    for name, draw in (
        ("success_rates.png", plot.plot_success_rates),
        ("band_error.png", plot.plot_band_error_histogram),
    ):
        fig, ax = plt.subplots(figsize=(7, 3.6))
        draw(result, ax=ax)
        save(fig, name)
    parameters = _numeric_parameters(result)
    if parameters:
        save(plot.plot_outcomes(result, parameters), "outcomes.png", dpi=80)
    return written


def _report(result: CampaignResult, table_name: str, figures: Sequence[str]) -> str:
    c = result.campaign
    rates = result.success_rates()
    delta = _clearance(c)
    lines = [
        f"# Campaign {c.name}",
        "",
        c.description,
        "",
        f"{c.samples} conditions x {len(c.controllers)} controllers = {len(result.rows)} runs, "
        f"seed {c.seed}; base scenario `{Path(c.source or '').name}`. Success: the run "
        f"completed, never touched the object, and |phi| <= {1e3 * delta:g} mm after "
        f"{c.settle_time:g} s. Intervals are 95 % Wilson score intervals.",
        "",
        "## What varies",
        "",
    ]
    lines += [f"- `{key}`: {json.dumps(spec)}" for key, spec in c.vary.items()]
    lines += [
        "",
        "## Success rates",
        "",
        "| controller | runs | successes | rate | 95 % interval | contacts | diverged | errors |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rates.to_dict("records"):
        lines.append(
            f"| {r['controller']} | {r['runs']} | {r['successes']} | {r['rate']:.3f} | "
            f"[{r['wilson_low']:.3f}, {r['wilson_high']:.3f}] | {r['contacts']} | "
            f"{r['diverged']} | {r['errors']} |"
        )
    lines += _breakdowns(result)
    lines += ["", f"The table, one row per condition x controller: `{table_name}`.", ""]
    lines += [f"![{name}]({name})" for name in figures]
    lines.append("")
    return "\n".join(lines)


def _breakdowns(result: CampaignResult) -> list[str]:
    """Success rates per value of each parameter drawn from a few values (a choice)."""
    table = result.table
    lines: list[str] = []
    for column in [c for c in table.columns if c not in ROW_COLUMNS]:
        values = sorted(table[column].dropna().unique().tolist())
        if not 1 < len(values) <= 6:
            continue
        lines += [
            "",
            f"### Success rate by `{column}`",
            "",
            "| controller | " + " | ".join(f"{v:g}" for v in values) + " |",
            "|---|" + "---|" * len(values),
        ]
        for name in result.campaign.controllers:
            mine = table[table["controller"] == name]
            cells = []
            for v in values:
                chosen = mine[mine[column] == v]
                cells.append(f"{chosen['success'].mean():.3f} (n = {len(chosen)})")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def _clearance(campaign: Campaign) -> float:
    return float(campaign.scenario.get("surface", {}).get("clearance", math.nan))
