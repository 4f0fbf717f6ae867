"""The errors as data: kinds, normalised solver statuses, fields that survive pickling."""

import pickle

import pytest

from flipopt.errors import (
    FailureKind,
    InfeasibleFlipError,
    PlanningError,
    SolverStatus,
    UnknownNameError,
    UnreachableError,
    normalise_status,
)


@pytest.mark.parametrize("raw, expected", [
    ("Infeasible_Problem_Detected", SolverStatus.INFEASIBLE),
    ("Maximum_Iterations_Exceeded", SolverStatus.ITERATION_LIMIT),
    ("Restoration_Failed", SolverStatus.NOT_CONVERGED),
    ("Solve_Succeeded", SolverStatus.SOLVED),
    ("SNOPT 32: major iteration limit reached", SolverStatus.ITERATION_LIMIT),
    ("SNOPT 13: nonlinear infeasibilities minimized", SolverStatus.INFEASIBLE),
    ("ErrorInvalidInput", SolverStatus.INVALID_INPUT),
    ("ErrForwardPassFail", SolverStatus.INFEASIBLE),
    ("ik_not_converged", SolverStatus.NOT_CONVERGED),
    ("", SolverStatus.NONE),
    ("something new", SolverStatus.UNKNOWN),
])
def test_raw_solver_statuses_are_normalised(raw, expected):
    assert normalise_status(raw) is expected
    assert PlanningError("x", kind=FailureKind.SOLVER_FAILURE, status=raw).solver_status is expected


def test_the_kind_is_an_enum_given_as_one_or_by_its_value():
    assert PlanningError("x", kind="solver failure").kind is FailureKind.SOLVER_FAILURE
    with pytest.raises(ValueError):
        PlanningError("x", kind="no such kind")
    assert UnreachableError("x", value=1.3).kind is FailureKind.UNREACHABLE
    assert issubclass(InfeasibleFlipError, PlanningError)


def test_fields_survive_pickling():
    errors = [
        InfeasibleFlipError("too far", asked_rotation_rad=4.2, largest_rotation_rad=3.6, velocity_margin=0.9,
                            binding_limits=("iiwa_joint_2 velocity",), largest_turn_rad=4.1),
        PlanningError("all", kind=FailureKind.ALL_PLANNERS_FAILED, joint="iiwa_joint_4", quantity="position",
                      causes=(PlanningError("one", kind=FailureKind.SOLVER_FAILURE, status="Restoration_Failed"),)),
        UnknownNameError("planner", "nope", ["ik", "opt"]),
    ]
    for error in errors:
        copy = pickle.loads(pickle.dumps(error))
        assert type(copy) is type(error) and str(copy) == str(error)
        state = {k: v for k, v in vars(error).items() if k != "causes"}
        assert {k: v for k, v in vars(copy).items() if k != "causes"} == state
        assert [str(c) for c in getattr(copy, "causes", ())] == [str(c) for c in getattr(error, "causes", ())]
    infeasible = pickle.loads(pickle.dumps(errors[0]))
    assert infeasible.binding_limits == ("iiwa_joint_2 velocity",) and infeasible.limit == 3.6
    assert infeasible.kind is FailureKind.INFEASIBLE_FLIP
