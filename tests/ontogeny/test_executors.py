"""The executors: one ``trial_pool`` interface, a process pool or Ray, the same results."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from ontogeny.cli import main
from ontogeny.executors import ExecutorError, current, map_trials, trial_pool, using

needs_ray = pytest.mark.skipif(
    importlib.util.find_spec("ray") is None,
    reason="--executor ray needs Ray: pip install 'ontogeny[cluster]' (in the test extra)",
)


def square(x: int) -> int:
    return x * x


def test_the_process_pool_is_the_default_and_a_choice_ends_with_its_context():
    assert current().executor == "process"
    with pytest.raises(ExecutorError, match="--executor must be one of process, ray, actual value"):
        using("dask").__enter__()
    with pytest.raises(
        ExecutorError, match="--address names a Ray cluster and needs --executor ray"
    ):
        using("process", "ray://head:10001").__enter__()
    assert current().executor == "process"
    assert map_trials(square, range(5), workers=2) == [0, 1, 4, 9, 16]


def test_a_bad_executor_on_the_command_line_is_one_error(capsys: pytest.CaptureFixture[str]):
    assert main(["eval", "tasks", "--trials", "1", "--executor", "dask"]) == 2
    assert capsys.readouterr().err == (
        "error: --executor must be one of process, ray, actual value: 'dask'\n"
    )


def without_timings(value):  # noqa: ANN001, ANN201
    """The JSON with wall-clock figures and file paths taken out."""
    if isinstance(value, dict):
        return {k: without_timings(v) for k, v in value.items()
                if k not in ("picture", "png") and not k.endswith(("wall_s", "cpu_s"))}  # fmt: skip
    if isinstance(value, list):
        return [without_timings(v) for v in value]
    return value


@needs_ray
def test_ray_pool_runs_the_same_calls_in_order():
    with using("ray"):
        with trial_pool(2) as pool:
            assert list(pool.map(square, range(6))) == [0, 1, 4, 9, 16, 25]
        assert map_trials(square, [3, 4], workers=2) == [9, 16]


@pytest.mark.slow
@needs_ray
def test_eval_tasks_on_a_local_ray_gives_the_process_pools_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    runs = {}
    for executor in ("process", "ray"):
        args = ["eval", "tasks", "--trials", "4", "--task", "face", "--workers", "2", "--json",
                "--out", str(tmp_path / executor), "--executor", executor]  # fmt: skip
        assert main(args) == 0
        runs[executor] = json.loads(capsys.readouterr().out)
    assert runs["ray"]["tasks"]["face"]["trials"] == 4
    assert without_timings(runs["ray"]) == without_timings(runs["process"])
