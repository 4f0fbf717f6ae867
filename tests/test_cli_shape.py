"""The shape of the CLI package (issue 29): small functions, so that a command reads top to bottom."""

import ast
from pathlib import Path

import flipopt.cli

CLI = Path(flipopt.cli.__file__).parent

LONGEST_FUNCTION = 40
"""The most lines a function of flipopt/cli/ may have (its signature, docstring and body)."""


def functions(path: Path) -> list[tuple[str, int]]:
    """(name, lines) of every function and method in ``path``, nested ones included."""
    tree = ast.parse(path.read_text(), filename=str(path))
    return [(node.name, node.end_lineno - node.lineno + 1) for node in ast.walk(tree)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno is not None]


def test_the_cli_is_a_package_of_modules():
    names = {p.stem for p in CLI.glob("*.py")}
    assert {"__init__", "parser", "output", "demo", "flip", "play", "perceive", "bench", "report", "feasibility",
            "robot"} <= names


def test_no_function_of_the_cli_is_over_40_lines():
    long = [f"{path.name}:{name} ({lines} lines)" for path in sorted(CLI.glob("*.py"))
            for name, lines in functions(path) if lines > LONGEST_FUNCTION]
    assert long == []


def test_the_walk_finds_a_long_function(tmp_path):
    path = tmp_path / "long.py"
    path.write_text("def outer():\n    def inner():\n" + "        x = 1\n" * 45 + "    return inner\n")
    assert dict(functions(path)) == {"outer": 48, "inner": 46}


def test_bench_and_robustness_share_one_command_builder():
    from flipopt.cli import bench

    source = (CLI / "bench.py").read_text()
    tree = ast.parse(source)
    calls = {node.name: {c.func.id for c in ast.walk(node) if isinstance(c, ast.Call) and isinstance(c.func, ast.Name)}
             for node in tree.body if isinstance(node, ast.FunctionDef)}
    assert {"prepare", "run_info"} <= calls["run_bench"] and {"prepare", "run_info"} <= calls["run_robustness"]
    assert bench.prepare and "command_line" not in calls["run_bench"] | calls["run_robustness"]


def test_a_run_records_a_command_that_parses_back_to_its_options():
    """command_line is the one place a command is written back from its options (run.json's ``command``)."""
    from flipopt.cli.common import command_line
    from flipopt.cli.parser import build_parser, join_negative_numbers

    for argv in (["bench", "--problems", "paper_table1", "--planners", "ik", "--sim", "--release-delay", "-0.005",
                  "--grasp-offset", "0.005", "--tracking", "lag", "--cell-com-offset=-0.02,0,0", "--limit", "3"],
                 ["robustness", "--box", "0.2,0.05,0.08", "--mass", "0.3", "--poses", "5", "--workers", "2"],
                 ["feasibility", "--margins", "1.0", "0.9", "--out", "envelope"]):
        args = build_parser().parse_args(join_negative_numbers(argv))
        command = command_line(args, always=("--workers",))
        assert command.startswith(f"flipopt {argv[0]} ")
        again = build_parser().parse_args(join_negative_numbers(command.split()[1:]))
        options = {k: v for k, v in vars(args).items() if k != "command_parser"}  # each parse has its parser
        assert {k: v for k, v in vars(again).items() if k != "command_parser"} == options, command
    assert "--release-delay=-0.005 --grasp-offset 0.005 --tracking lag" in command_line(
        build_parser().parse_args(["bench", "--problems", "p", "--release-delay=-0.005", "--grasp-offset", "0.005",
                                   "--tracking", "lag"]))


def test_the_cli_reference_names_every_command_and_option():
    import argparse

    from flipopt.cli.parser import build_parser, subcommand

    text = (Path(__file__).resolve().parents[1] / "docs" / "cli.md").read_text()
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = [f"{name}: section" for name in sub.choices if f"\n## {name}\n" not in text]
    missing += [f"{name}: {flag}" for name in sub.choices for action in subcommand(parser, name)._actions
                for flag in action.option_strings[-1:] if flag != "--help" and f"`{flag}" not in text]
    assert missing == []
