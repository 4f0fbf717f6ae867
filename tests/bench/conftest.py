"""A stand-in executor for tests of how studies and pages are assembled (no planning, no simulation)."""

from flipopt.bench import BenchRow
from flipopt.bench.executors import Executor


class RecordingExecutor(Executor):
    """Answers every task at once with a row that encodes its perturbation (no simulation)."""

    name = "recorder"

    def __init__(self):
        self.tasks = []

    def run(self, tasks, progress=None):
        self.tasks += tasks
        return [BenchRow(t.problem_id, t.planner, True, "", 0.0, sim_success=str(t.perturbation.release_delay_s
                                                                                 < 0.004).lower(),
                         final_tilt_deg=f"{t.perturbation.sim_box(t.box).mass:.2f}") for t in tasks]
