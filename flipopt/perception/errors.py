"""The perception's error."""

from __future__ import annotations

from flipopt.errors import FlipoptError


class PerceptionError(FlipoptError):
    """The camera's image does not show exactly one graspable box: none, several, partly out of view,
    too few points, or too large for the gripper; the message says what was seen and what to change."""
