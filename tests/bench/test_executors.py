"""Executors: a process pool and a Dask cluster give the rows a serial run gives, in the same order."""

from dataclasses import replace

import pytest

from flipopt.bench import BenchTask, make_executor, run_benchmark
from flipopt.bench.executors import DaskExecutor, ProcessExecutor, SerialExecutor
from flipopt.box import BoxPose
from flipopt.errors import InvalidValueError, UnknownNameError
from flipopt.scenario import load_problem_set


@pytest.fixture(scope="module")
def paper():
    return load_problem_set("problems/paper_table1.toml")


@pytest.fixture(scope="module")
def serial_plans(paper):
    return run_benchmark(paper, ["opt", "ik", "ruckig"])


def test_process_pool_plans_what_a_serial_run_plans(paper, serial_plans):
    parallel = run_benchmark(paper, ["opt", "ik", "ruckig"], executor=make_executor(workers=2))
    assert [r.outcome() for r in parallel] == [r.outcome() for r in serial_plans]
    assert [(r.planner, r.problem_id) for r in parallel] == [(p, i) for p in ("opt", "ik", "ruckig")
                                                              for i, _ in paper.poses]


def test_dask_cluster_plans_what_a_serial_run_plans(paper, serial_plans):
    rows = run_benchmark(paper, ["opt", "ik", "ruckig"], executor=make_executor("dask", workers=2))
    assert [r.outcome() for r in rows] == [r.outcome() for r in serial_plans]


def test_simulated_flips_are_the_same_in_parallel_and_in_any_order(paper):
    few = replace(paper, poses=paper.poses[:3])
    serial = run_benchmark(few, ["ik"], simulate=True)
    assert all(r.sim_success in ("true", "false") and r.final_tilt_deg for r in serial)
    parallel = run_benchmark(few, ["ik"], simulate=True, executor=ProcessExecutor(2))
    assert [r.outcome() for r in parallel] == [r.outcome() for r in serial]
    backwards = run_benchmark(replace(few, poses=few.poses[::-1]), ["ik"], simulate=True)
    assert [r.outcome() for r in backwards[::-1]] == [r.outcome() for r in serial]


def test_noise_seed_is_stable_across_processes():
    task = BenchTask("r007", "ik", BoxPose(0.5, 0.0, 0.0))
    assert task.seed == 2749546855  # crc32(b"r007"): never Python's per-process salted hash


def test_progress_is_reported_for_every_task(paper):
    seen = []
    few = replace(paper, poses=paper.poses[:3])
    run_benchmark(few, ["ruckig"], executor=ProcessExecutor(2), progress=lambda d, t: seen.append((d, t)))
    assert seen == [(1, 3), (2, 3), (3, 3)]


def test_executor_choice_and_errors():
    assert isinstance(make_executor(), SerialExecutor)
    assert isinstance(make_executor(workers=3), ProcessExecutor)
    assert isinstance(make_executor("dask", workers=1), DaskExecutor)
    with pytest.raises(InvalidValueError, match="at least 1"):
        make_executor(workers=0)
    with pytest.raises(UnknownNameError, match="available: serial, process, dask"):
        make_executor("ray")
    with pytest.raises(InvalidValueError, match="scheduler address is for the dask executor"):
        make_executor("process", workers=2, address="tcp://127.0.0.1:8786")
    with pytest.raises(InvalidValueError) as info:  # an option that would do nothing
        make_executor("serial", workers=2)
    assert "--workers 2" in str(info.value)
