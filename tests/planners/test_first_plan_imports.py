"""The planning path imports no plotting library: a fresh process plans with ``ruckig`` (and ``ik``)
and must not have imported matplotlib."""

import subprocess
import sys

CODE = """
import sys
import flipopt
plan = flipopt.plan_flip((0.6, 0.0, 0.0), planner=sys.argv[1])
from flipopt.runtime.deferred import DeferredModule
print(sorted(m for m, module in sys.modules.items() if m.split('.')[0] in ('matplotlib', 'PIL', 'pybullet')
             and not isinstance(module, DeferredModule)))  # a stand-in is not the library
"""


def _modules_after_plan(planner: str) -> str:
    done = subprocess.run([sys.executable, "-c", CODE, planner], capture_output=True, text=True, check=True)
    return done.stdout.strip().splitlines()[-1]


def test_planning_with_ruckig_imports_no_plotting_or_simulation_library():
    assert _modules_after_plan("ruckig") == "[]"


def test_planning_with_ik_imports_no_plotting_library():
    # TOPP-RA 0.6.10 imports matplotlib.pyplot at module level; flipopt.runtime.deferred stands in for it
    assert _modules_after_plan("ik") == "[]"


PLOT_AFTER_TOPPRA = """
import sys
from flipopt.planners.ik_interp import import_toppra
import_toppra()
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from toppra.algorithm import algorithm
assert algorithm.plt.figure is plt.figure
fig, ax = plt.subplots()
ax.plot([0, 1], [0, 1])
fig.savefig(sys.argv[1])
print(type(sys.modules["matplotlib.pyplot"]).__name__)
"""


def test_plots_still_work_after_the_deferred_import(tmp_path):
    out = tmp_path / "plot.png"
    done = subprocess.run([sys.executable, "-c", PLOT_AFTER_TOPPRA, str(out)], capture_output=True, text=True,
                          check=True)
    assert out.stat().st_size > 1000 and done.stdout.strip() == "module"  # the real pyplot, in its place


def test_the_one_off_work_is_done_in_prepare_and_counted_within_the_plan_time():
    from flipopt.box import Box, BoxPose
    from flipopt.grasp import plan_grasp
    from flipopt.physics import FlipSpec
    from flipopt.problem import PlanRequest
    from flipopt.planners.optimization import OptimizationPlanner
    from flipopt.planners.ruckig_planner import RuckigPlanner

    request = PlanRequest(box=Box(), box_pose=BoxPose(0.6, 0.0, 0.0), flip=FlipSpec("quarter"))
    ruckig = RuckigPlanner()
    plan = ruckig.plan(request)
    assert 0.0 < plan.diagnostics.setup_s <= plan.diagnostics.plan_time_s
    kept = ruckig.releases.best(ruckig.releases.problem(request, plan.grasp))  # kept for later plans
    assert ruckig.releases.best(ruckig.releases.problem(request, plan.grasp)) is kept
    opt = OptimizationPlanner()
    grasp = plan_grasp(request.box, request.box_pose, opt.robot)
    opt.prepare(request, grasp)
    built = opt.programme(request, grasp)  # what its solve uses: built already, by prepare
    assert opt.programme(request, grasp) is built and len(opt._solvers) == 1
