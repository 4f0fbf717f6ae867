"""The robustness study: what each perturbation does to the cell, and how the study is assembled."""

import math
from dataclasses import replace

import numpy as np
import pytest

from flipopt.bench import BenchTask, Perturbation
from flipopt.bench.robustness import (FACTORS, plot_sensitivity, read_study, run_study, success_table,
                                      summarise_study, write_study)
from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, UnknownNameError
from flipopt.planning import plan_flip
from flipopt.run import run_flip
from flipopt.scenario import load_problem_set
from flipopt.sim.executor import ExecutionConfig, execute
from flipopt.sim.scene import Scene
from flipopt.trajectory import Trajectory

from tests.bench.conftest import RecordingExecutor

POSE = BoxPose(0.55, 0.1, 0.3)


@pytest.fixture(scope="module")
def plan():
    return plan_flip(POSE, planner="ik")


def test_a_late_or_early_release_lets_go_of_the_box_that_much_later_or_earlier(plan):
    with Scene(Box()) as scene:
        on_time = execute(scene, plan.trajectory, POSE)
        late = execute(scene, plan.trajectory, POSE, ExecutionConfig(release_delay_s=0.01))
        early = execute(scene, plan.trajectory, POSE, ExecutionConfig(release_delay_s=-0.004))
        short = Trajectory(np.array([0.0, 0.05, 0.1, 0.2]), np.tile(plan.trajectory.q[0], (4, 1)), np.zeros((4, 7)),
                           np.zeros((4, 7)), np.array([0.08, 0.06, 0.06, 0.08]), "test", 0.1)
        with pytest.raises(InvalidValueError, match="before the fingers have closed on the box"):
            execute(scene, short, POSE, ExecutionConfig(release_delay_s=-0.06))
    delay = late.separation_time - on_time.separation_time
    assert 0.008 <= delay <= 0.012, delay
    advance = on_time.separation_time - early.separation_time
    assert 0.002 <= advance <= 0.006, advance
    assert early.separation_time < plan.release_time + 0.003  # the fingers opened before the planned instant
    # the arm is on the plan's clock (an earlier opening changes the fingers' load on it a little)
    assert math.isclose(on_time.max_tracking_error_rad, late.max_tracking_error_rad, rel_tol=0.01)
    assert math.isclose(on_time.max_tracking_error_rad, early.max_tracking_error_rad, rel_tol=0.01)
    with pytest.raises(InvalidValueError, match="release_delay_s"):
        ExecutionConfig(release_delay_s=-0.1)


def test_the_cell_holds_the_perturbed_box_and_the_plan_the_nominal_one():
    box = Perturbation(friction=0.5, mass_kg=0.35).sim_box(Box())
    assert (box.friction, box.mass, box.size) == (0.5, 0.35, Box().size)
    with Scene(box) as scene:
        info = scene.pb.getDynamicsInfo(scene.box_id, -1, physicsClientId=scene.client)
        assert math.isclose(info[0], 0.35) and math.isclose(info[1], 0.5)
        run = run_flip(POSE, planner="ik", perceive=False, scene=scene, sim_box=box, grasp_offset_m=0.01)
    assert run.plan.request.box == Box()
    shift = np.subtract([run.plan.request.box_pose.x, run.plan.request.box_pose.y], [POSE.x, POSE.y])
    assert np.allclose(shift, 0.01 * np.array([math.cos(POSE.yaw), math.sin(POSE.yaw)]))


def test_perturbations_are_validated():
    assert Perturbation(release_delay_s=-0.005).release_delay_s == -0.005  # an early release
    for delay in (-0.1, 0.1, math.nan):
        with pytest.raises(InvalidValueError, match="release_delay_s"):
            Perturbation(release_delay_s=delay)
    with pytest.raises(InvalidValueError, match="release_jitter_s"):
        Perturbation(release_jitter_s=0.05)
    with pytest.raises(InvalidValueError, match="release_jitter_s"):
        Perturbation(release_jitter_s=-0.001)
    with pytest.raises(InvalidValueError, match=r"under 0\.1 s"):
        Perturbation(release_delay_s=-0.06, release_jitter_s=0.045)
    with pytest.raises(UnknownNameError, match="ideal, lag"):
        Perturbation(tracking="perfect")
    with pytest.raises(InvalidValueError, match="noise_sigma_m"):
        Perturbation(noise_sigma_m=0.1)
    with pytest.raises(InvalidValueError, match=r"Box\.friction"):
        Perturbation(friction=5.0).sim_box(Box())


def test_release_jitter_is_seeded_by_the_pose_id_and_scales_with_its_level():
    def jitter(pose_id: str, level: float) -> float:
        return BenchTask(pose_id, "ik", POSE, perturbation=Perturbation(release_jitter_s=level)).release_jitter_s()

    draws = [jitter(f"r{i:03d}", 0.01) for i in range(200)]
    assert all(-0.01 <= d <= 0.01 for d in draws) and len(set(draws)) == 200
    assert min(draws) < -0.008 and max(draws) > 0.008  # it spans the interval
    assert abs(np.mean(draws)) < 0.002
    assert jitter("r007", 0.01) == jitter("r007", 0.01) == 5 * jitter("r007", 0.002)  # common random numbers
    assert jitter("r007", 0.0) == 0.0


def test_the_new_factors_are_realised_by_their_perturbations():
    from flipopt.bench.robustness import conditions

    realised = {(f.name, f.shown(level)): p for f, level, p in conditions()}
    assert realised[("early release", "5")].release_delay_s == -0.005
    assert realised[("early release", "0")] == Perturbation()
    assert realised[("release jitter", "10")].release_jitter_s == 0.01
    assert realised[("tracking lag", "lag")].tracking == "lag" and realised[("tracking lag", "ideal")] == Perturbation()


def test_study_flies_each_distinct_condition_once_and_reports_it_under_each_factor():
    problems = load_problem_set("problems/paper_table1.toml")
    recorder = RecordingExecutor()
    rows = run_study(problems, ["ik", "opt"], n_poses=3, executor=recorder)
    distinct = 1 + sum(len(f.levels) - 1 for f in FACTORS)  # the nominal cell is a level of every factor
    assert len(recorder.tasks) == distinct * 2 * 3
    assert len(rows) == sum(len(f.levels) for f in FACTORS) * 2 * 3
    assert all(t.simulate and t.perceive for t in recorder.tasks)
    table = success_table(rows)
    assert table[("late release", 0.002, "ik")] == (3, 3) and table[("late release", 0.005, "opt")] == (0, 3)
    masses = {r.row.final_tilt_deg for r in rows if r.factor == "box mass" and r.level == 0.4}
    assert masses == {"0.40"}
    nominal = {r.row.final_tilt_deg for r in rows if r.factor == "friction"}
    assert nominal == {"0.20"}


def test_study_outputs(tmp_path):
    problems = load_problem_set("problems/paper_table1.toml")
    rows = run_study(problems, ["ik"], n_poses=2, executor=RecordingExecutor())
    text = summarise_study(rows, problems, 2, run_info="Run: x")
    assert "## late release [ms]" in text and "| 10 | 0/2 (0-66 %) |" in text and "| 2 | 2/2 (34-100 %) |" in text
    assert "## early release [ms]" in text and "## release jitter [ms, uniform +-]" in text
    assert "## tracking lag [tracking model]" in text and "| lag | 2/2 (34-100 %) |" in text
    path = write_study(rows, tmp_path / "r.csv")
    assert path.read_text().splitlines()[0].startswith("factor,level,problem_id")
    assert read_study(path) == rows
    assert plot_sensitivity(rows, tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    assert "## box mass [kg (planned for 0.2)]" in text and "friction 0.8, release on time" in text
    sugar = problems.with_box(Box((0.175, 0.038, 0.089), 0.514))
    text = summarise_study(run_study(sugar, ["ik"], n_poses=2, executor=RecordingExecutor()), sugar, 2)
    assert "## box mass [kg (planned for 0.514)]" in text and ", 0.514 kg, ideal tracking" in text


def test_a_cell_box_heavy_at_one_end_is_the_planned_box_with_its_centre_of_mass_moved():
    box = Perturbation(com_offset_m=(0.025, 0.0, 0.0)).sim_box(Box())
    assert box == Box(com_offset=(0.025, 0.0, 0.0))
    assert Perturbation().sim_box(Box(com_offset=(0.0, 0.0, 0.01))).com_offset == (0.0, 0.0, 0.01)


@pytest.mark.slow
def test_the_real_study_on_two_poses(tmp_path):
    problems = load_problem_set("problems/random100.toml")
    rows = run_study(replace(problems, poses=problems.poses[:2]), ["ik"], n_poses=2)
    table = success_table(rows)
    assert table[("perception noise", 0.001, "ik")] == table[("friction", 0.8, "ik")]
    assert all(r.row.sim_success in ("true", "false") for r in rows)
