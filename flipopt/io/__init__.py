"""Export and import: the exchange files ``flip.csv`` (trajectory) and ``flip.json`` (metadata, the
records of :mod:`flipopt.records`). See ``docs/exchange-format.md`` for the format.
"""

from flipopt.io.flipfile import (
    CSV_HEADER,
    SCHEMA,
    flip_paths,
    read_flip,
    read_trajectory_csv,
    write_flip,
    write_trajectory_csv,
)

__all__ = [
    "CSV_HEADER",
    "SCHEMA",
    "flip_paths",
    "read_flip",
    "read_trajectory_csv",
    "write_flip",
    "write_trajectory_csv",
]
