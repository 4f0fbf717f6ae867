"""Stubbing long work for tests of what comes before it (argument checks, refusals, outputs)."""

from __future__ import annotations

import importlib
import pkgutil
import sys
from collections.abc import Callable
from typing import Any

import pytest

import flipopt
import flipopt.cli


def replace(monkeypatch: pytest.MonkeyPatch, target: str, replacement: Callable[..., Any]) -> None:
    """Replace the dotted ``target`` (``module.name`` or ``module.Class.attribute``) with ``replacement``
    where it is defined and in every loaded flipopt module that bound it by name (``from m import name``),
    the CLI's command modules included: they are imported first, so that none binds the stub later and
    keeps it after the test."""
    for command in pkgutil.iter_modules(flipopt.cli.__path__):
        if command.name != "__main__":  # which would run the CLI
            importlib.import_module(f"flipopt.cli.{command.name}")
    parts = target.split(".")
    for split in range(len(parts) - 1, 0, -1):  # the longest importable module, then attributes
        try:
            owner: Any = importlib.import_module(".".join(parts[:split]))
        except ImportError:
            continue
        break
    for part in parts[split:-1]:
        owner = getattr(owner, part)
    original = getattr(owner, parts[-1])
    if parts[-1] in flipopt.__all__:  # bind the package's lazy name (flipopt.plan_flip) to the original now,
        getattr(flipopt, parts[-1])  # so that it is stubbed and restored, never first bound to the stub
    bound = [] if split < len(parts) - 1 else [  # a class's attribute: every binding of the class sees it
        module for name, module in list(sys.modules.items())
        if name.startswith("flipopt") and module is not None and vars(module).get(parts[-1]) is original]
    monkeypatch.setattr(owner, parts[-1], replacement)
    for module in bound:
        monkeypatch.setattr(module, parts[-1], replacement)
