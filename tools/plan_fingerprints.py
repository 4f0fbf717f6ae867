"""Fingerprints of planned flips, to show that a change leaves the motions as they were.

Plans 20 poses of random200 (quarter and half flips, flips to a place from place100, a cylinder) with
``ik``, ``ruckig`` and ``opt`` through :func:`flipopt.plan_flip`, and writes one ``.npz`` of every
trajectory (t, q, qd, qdd, gripper) with a SHA-256 of its arrays. Run it on two trees, then compare:

    PYTHONPATH=<tree> python tools/plan_fingerprints.py plan OUT.npz
    python tools/plan_fingerprints.py compare BEFORE.npz AFTER.npz

``compare`` prints, per plan, whether the hashes agree and, where they do not, the largest joint-position
difference [rad] and the motion durations' difference [s].
"""

from __future__ import annotations

import hashlib
import sys

import numpy as np

CASES = (
    [(f"r{i:03d}", "quarter", None, None) for i in range(10)]
    + [(f"r{i:03d}", "half", None, None) for i in range(10, 14)]
    + [(f"r{i:03d}", "quarter", "place", None) for i in range(14, 18)]
    + [(f"r{i:03d}", "quarter", None, "ycb-tomato-soup-can") for i in range(18, 20)]
)
"""(pose id, flip, 'place' for place100's target, catalogue object or None)."""


def plan_all(out: str) -> None:
    import flipopt
    from flipopt.scenario import load_problem_set

    random200, place100 = load_problem_set("random200"), load_problem_set("place100")
    arrays: dict[str, np.ndarray] = {}
    for pose_id, flip, place, obj in CASES:
        pose = random200.scenario(pose_id).box_pose
        land_at = place100.land_at[pose_id] if place else None
        planners = ("ik", "opt") if flip == "half" else ("ik", "ruckig", "opt")
        for planner in planners:
            name = f"{pose_id}-{flip}-{'place' if place else 'free'}-{obj or 'box'}-{planner}"
            try:
                plan = flipopt.plan_flip(pose, planner=planner, flip=flip, land_at=land_at, box=obj)
            except flipopt.FlipoptError as exc:
                print(f"{name}: refused: {type(exc).__name__}: {exc}"[:200], flush=True)
                continue
            traj = plan.trajectory
            stack = [np.asarray(traj.t), np.asarray(traj.q), np.asarray(traj.qd), np.asarray(traj.qdd),
                     np.asarray(traj.gripper)]
            digest = hashlib.sha256(b"".join(np.ascontiguousarray(a, dtype=float).tobytes() for a in stack))
            arrays[f"{name}|t"], arrays[f"{name}|q"] = stack[0], stack[1]
            arrays[f"{name}|sha"] = np.frombuffer(digest.digest(), dtype=np.uint8)
            print(f"{name}: {digest.hexdigest()[:16]} duration {traj.duration:.6f} s", flush=True)
    np.savez(out, **arrays)


def compare(before: str, after: str) -> int:
    a, b = np.load(before), np.load(after)
    names = sorted({k.split("|")[0] for k in a.files} | {k.split("|")[0] for k in b.files})
    bad = 0
    for name in names:
        if f"{name}|sha" not in a.files or f"{name}|sha" not in b.files:
            print(f"{name}: planned in only one run")
            bad += 1
            continue
        if np.array_equal(a[f"{name}|sha"], b[f"{name}|sha"]):
            print(f"{name}: same hash")
            continue
        qa, qb, ta, tb = a[f"{name}|q"], b[f"{name}|q"], a[f"{name}|t"], b[f"{name}|t"]
        dq = float(np.abs(qa - qb).max()) if qa.shape == qb.shape else float("inf")
        dt = abs(float(ta[-1] - tb[-1]))
        ok = name.endswith("-opt") and dq <= 1e-6 and dt <= 1e-6
        bad += not ok
        print(f"{name}: hash differs; max |dq| {dq:.3g} rad, duration differs by {dt:.3g} s"
              f"{' (within 1e-6: opt)' if ok else ' FAILED'}")
    print(f"{len(names) - bad} of {len(names)} agree")
    return 1 if bad else 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["plan"]:
        plan_all(sys.argv[2])
    elif sys.argv[1:2] == ["compare"]:
        sys.exit(compare(sys.argv[2], sys.argv[3]))
    else:
        sys.exit(__doc__)
