"""``run --scheduler ADDRESS``: the sessions of a batch on an existing Dask cluster.

Each session is one task, analysed by :func:`run_on_worker` exactly as a local run does
(same :func:`~kitchenact_cli.run.session.run_session`, same files), so results are identical to
a local run except for the timing fields. Workers read the recordings, models, calibration
and recipes, and write the result folders, through the same paths as the client: they
need a shared file system (or the same machine) and kitchenact installed. Paths are made
absolute on the client, since a worker's working directory is its own.

dask.distributed is optional: ``pip install 'kitchenact[cluster]'``.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator, Sequence
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from kitchenact_cli.run.defaults import resolve_file
from kitchenact_cli.errors import ConfigError, KitchenactError
from kitchenact_cli.activity.recipes import resolve_recipes_dir
from kitchenact_cli.run.session import RunOptions, bug_line, load_resources, run_session

log = logging.getLogger("kitchenact")

CONNECT_TIMEOUT_S = 10.0


def run_on_worker(path: Path, out_dir: Path, options: RunOptions
                  ) -> tuple[dict[str, Any] | None, str | None]:
    """One session on a worker: its summary, or the one-line error of a bad input.

    Resources are loaded once per worker process (``load_resources`` caches them).
    """
    try:
        resources = load_resources(options)
        return run_session(path, out_dir, resources, options), None
    except KitchenactError as exc:
        return None, str(exc)
    except Exception as exc:  # noqa: BLE001 (a bug in one session must not end the batch)
        return None, bug_line(path, exc)


def absolute_options(options: RunOptions) -> RunOptions:
    """Make every path of the options absolute, with the defaults resolved on the client.

    The defaults are ``calib/``, ``models/``, ``recipes/`` of this working directory.
    """
    changes: dict[str, Path] = {}
    for field in fields(options):
        value = getattr(options, field.name)
        if isinstance(value, Path):
            changes[field.name] = value.resolve()
    calib = resolve_file("calib", options.calib)
    models = resolve_file("models", options.models)
    if calib is not None:
        changes["calib"] = calib.resolve()
    if models is not None:
        changes["models"] = models.resolve()
    changes["recipes"] = resolve_recipes_dir(options.recipes).resolve()
    return replace(options, **changes)  # type: ignore[arg-type]


def _client(address: str) -> Any:
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(
            "--scheduler needs dask.distributed: pip install 'kitchenact[cluster]'"
        ) from None
    try:
        return Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(
            f"cannot reach the Dask scheduler at {address} ({exc}); "
            "start one (dask scheduler) or check --scheduler"
        ) from None


def run_on_cluster(address: str, targets: Sequence[tuple[Path, Path]], options: RunOptions
                   ) -> Iterator[tuple[Path, dict[str, Any] | None, str | None]]:
    """Analyse sessions on the Dask cluster at ``address``, yielding each as it finishes.

    Args:
        address: the scheduler (``tcp://host:8786``).
        targets: each recording with its result folder (:func:`session_dirs`).
        options: the run's options (made absolute here).

    Yields:
        ``(recording, summary, None)`` or ``(recording, None, error)`` in completion order;
        a session whose worker died is an error, the others go on.

    Raises:
        ConfigError: dask.distributed is not installed, or the scheduler cannot be reached.

    """
    options = absolute_options(options)
    client = _client(address)
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    try:
        futures = [
            client.submit(run_on_worker, path.resolve(), out_dir.resolve(), options,
                          pure=False)
            for path, out_dir in targets
        ]
        paths = {future.key: path for future, (path, _) in zip(futures, targets, strict=True)}
        for future in as_completed(futures, loop=client.loop):
            path = paths[future.key]
            try:
                summary, error = future.result()
            except KilledWorker as exc:
                summary, error = None, f"{path}: the worker analysing it died ({exc})"
            yield path, summary, error
    finally:
        client.close()

