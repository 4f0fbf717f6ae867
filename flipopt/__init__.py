"""flipopt: plan, check, simulate and export box flips for a KUKA LBR iiwa 14 with a WSG-50 gripper."""

__version__ = "0.1.0"
