"""Where the trials of an experiment run: a process pool on this machine, or Ray (local or a cluster).

Both are a ``concurrent.futures.Executor``, so an experiment's fan-out is written once
(``pool.map`` in order, ``pool.submit`` with ``as_completed``) and only its pool's creation line
names this module::

    with trial_pool(workers) as pool:          # was: ProcessPoolExecutor(max_workers=workers)
        results = list(pool.map(run_trial, specs))

The command line chooses the engine for everything it starts (``--executor process|ray``,
``--address``) with ``using(...)``; the same trials run with the same seeds either way, so the
results are the same (timings aside). On Ray each trial is a task; Ray keeps its worker processes
for later tasks, so numba's compiled functions (cached on disk by ``grounding.jit``) load once per
worker, as in the process pool. Ray is the optional ``cluster`` extra (``pip install
'ontogeny[cluster]'``); every node of a cluster needs ontogeny installed (or the driver's
``PYTHONPATH`` reaching it, as a local Ray started here inherits it).
"""

from __future__ import annotations

import contextvars
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from kb.errors import OntogenyError

EXECUTORS = ("process", "ray")
"""The engines ``--executor`` may name."""


class ExecutorError(OntogenyError, ValueError):
    """Raised when the chosen executor cannot run: an unknown name, Ray missing or unreachable."""


@dataclass(frozen=True)
class Choice:
    """The engine trials run on: ``process`` or ``ray`` (at ``address``; None: a local Ray)."""

    executor: str = "process"
    address: str | None = None

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise ExecutorError(
                f"--executor must be one of {', '.join(EXECUTORS)}, actual value: {self.executor!r}"
            )
        if self.address is not None and self.executor != "ray":
            raise ExecutorError(
                f"--address names a Ray cluster and needs --executor ray, actual executor: "
                f"{self.executor!r}"
            )


DEFAULT = Choice()
_CHOICE: contextvars.ContextVar[Choice | None] = contextvars.ContextVar("executor", default=None)


def current() -> Choice:
    """The engine in force (``process`` unless a caller chose otherwise with ``using``)."""
    return _CHOICE.get() or DEFAULT


@contextmanager
def using(executor: str = "process", address: str | None = None) -> Iterator[Choice]:
    """Run every ``trial_pool`` opened inside on ``executor`` (at ``address`` for Ray).

    Raises:
        ExecutorError: an unknown executor, or an address without Ray.
    """
    token = _CHOICE.set(Choice(executor, address))
    try:
        yield current()
    finally:
        _CHOICE.reset(token)


def trial_pool(workers: int) -> Executor:
    """An executor of ``workers`` parallel trials on the engine in force (``current()``)."""
    choice = current()
    if choice.executor == "ray":
        return RayPool(workers, choice.address)
    return ProcessPoolExecutor(max_workers=workers)


def map_trials(
    fn: Callable[..., Any],
    args: Iterable[Any],
    *,
    workers: int = 1,
    progress: Callable[[Any], None] | None = None,
) -> list[Any]:
    """``fn(arg)`` for every arg, in order, over ``workers`` (1: in this process)."""
    out: list[Any] = []
    if workers <= 1:
        items: Iterable[Any] = map(fn, args)
        for result in items:
            out.append(result)
            if progress:
                progress(result)
        return out
    with trial_pool(workers) as pool:
        for result in pool.map(fn, args):
            out.append(result)
            if progress:
                progress(result)
    return out


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ExecutorError("--executor ray needs Ray: pip install 'ontogeny[cluster]'") from None
    return ray


def ray_started(workers: int, address: str | None) -> Any:
    """The ``ray`` module, connected: to ``address``, or to a local Ray of ``workers`` CPUs
    started now (kept for the rest of this process; Ray stops it at exit)."""
    ray = _ray()
    if ray.is_initialized():
        return ray
    options: dict[str, Any] = {
        "include_dashboard": False,
        "log_to_driver": False,
        "logging_level": "ERROR",
        "configure_logging": True,
    }
    path = os.environ.get("PYTHONPATH")
    if path:  # a checkout that is not installed: the workers import it as the driver does
        options["runtime_env"] = {"env_vars": {"PYTHONPATH": path}}
    try:
        if address is None:
            ray.init(num_cpus=max(1, workers), **options)
        else:
            ray.init(address=address, **options)
    except (ConnectionError, RuntimeError, ValueError) as error:
        where = address or "a local Ray"
        raise ExecutorError(
            f"--executor ray could not start or reach {where}: {str(error).splitlines()[0]}"
        ) from None
    return ray


class RayPool(Executor):
    """A ``concurrent.futures.Executor`` whose calls are Ray tasks (one CPU each)."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        self._ray = ray_started(workers, address)
        self._remote: dict[Callable[..., Any], Any] = {}

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        remote = self._remote.get(fn)
        if remote is None:
            # max_retries=0: a trial that fails raises, as in the process pool, never reruns.
            remote = self._remote[fn] = self._ray.remote(num_cpus=1, max_retries=0)(fn)
        return remote.remote(*args, **kwargs).future()

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Nothing to stop: Ray's workers stay for the process's next pool (and its numba)."""


def choose(executor: str = "process", address: str | None = None) -> Choice:
    """Set the engine for the rest of the current context (a command's run: ``ontogeny.cli.main``
    runs each command in a context of its own).

    Raises:
        ExecutorError: an unknown executor, or an address without Ray.
    """
    choice = Choice(executor, address)
    _CHOICE.set(choice)
    return choice
