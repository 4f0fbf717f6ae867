"""The measured error of both estimators over 100 seeded poses with 1 mm depth noise (one render a
pose, both estimators on the same segment). Prints the table of docs/perception.md (pytest -s)."""

import numpy as np

from tools.perception_errors import markdown_table, measure, random_poses, summarise


def test_random_poses_cover_the_workspace():
    poses = random_poses(100, seed=0)
    r = np.array([np.hypot(p.x, p.y) for p, _ in poses])
    az = np.degrees([np.arctan2(p.y, p.x) for p, _ in poses])
    assert r.min() >= 0.42 and r.max() <= 0.80 and np.abs(az).max() <= 135
    assert sum(aligned for _, aligned in poses) == 50


def test_measured_error_table():
    summary = summarise(measure(100, seed=0, noise_sigma=0.001))
    print("\n" + markdown_table(summary))
    default = summary[("min-area-rect", "all")]
    assert default["position_p95_mm"] <= 3.0
    assert default["yaw_p95_deg"] <= 1.0
    # the paper's method fails on axis-aligned boxes (Sec. VI.A), and is much worse there than at random yaws
    assert summary[("corners", "axis-aligned")]["yaw_p50_deg"] > 3 * summary[("corners", "random")]["yaw_p50_deg"]
    assert summary[("corners", "axis-aligned")]["position_p95_mm"] > 10
