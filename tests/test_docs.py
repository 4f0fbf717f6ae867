"""The docs cannot drift: every module is on the architecture page, and what the README quotes is
what the commands print and what the results files hold."""

import re
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARCHITECTURE = ROOT / "docs" / "architecture.md"


def _architecture_rows() -> list[list[str]]:
    """The backticked names in the first cell of each row of the page's "where each part lives" tables."""
    rows = []
    for line in ARCHITECTURE.read_text().splitlines():
        if line.startswith("| `"):
            rows.append(re.findall(r"`([^`]+)`", line.split("|")[1]))
    return rows


def _documented_paths() -> set[str]:
    """Paths named by the rows; ``a/b.py``, ``c.py`` in one cell names ``a/c.py`` too."""
    paths = set()
    for names in _architecture_rows():
        folder = ""
        for name in names:
            if "/" in name:
                folder = name.rsplit("/", 1)[0] + "/"
                paths.add(name)
            elif folder:
                paths.add(folder + name)
    return paths


def test_every_module_is_on_the_architecture_page():
    """Each ``flipopt/**/*.py`` has a row (a sub-package's ``__init__.py`` is its modules' rows)."""
    documented = _documented_paths()
    modules = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "flipopt").rglob("*.py"))
    packages = [m for m in modules if m.endswith("/__init__.py") and m != "flipopt/__init__.py"]
    missing = [m for m in modules if m not in documented and m not in packages]
    assert missing == [], f"modules without a row in docs/architecture.md: {', '.join(missing)}"


def test_every_path_on_the_architecture_page_exists():
    stale = sorted(p for p in _documented_paths() if not (ROOT / p.rstrip("/")).exists())
    assert stale == [], f"docs/architecture.md names paths that do not exist: {', '.join(stale)}"


README = ROOT / "README.md"
RESULTS = ROOT / "docs" / "results"


def _readme() -> str:
    """The README without bold marks and line breaks (the figures are compared, not their layout)."""
    return " ".join(README.read_text().replace("**", "").split())


def _rows(run: str):
    from flipopt.bench.summary import read_results

    return read_results(RESULTS / run / "results.csv")


def _by_planner(rows) -> dict[str, list]:
    out: dict[str, list] = {}
    for r in rows:
        out.setdefault(r.planner, []).append(r)
    return out


def _upright(rows) -> str:
    return f"{sum(r.sim_success == 'true' for r in rows)}/{len(rows)}"


def _solved(rows) -> int:
    return sum(r.solved for r in rows)


def _wilson(rows) -> str:
    from flipopt.bench.summary import wilson_interval

    lo, hi = wilson_interval(sum(r.sim_success == "true" for r in rows), len(rows))
    return f"{100 * lo:.1f}-{100 * hi:.1f} %"


def _ms(seconds: float) -> str:
    return f"{1000 * seconds:.0f} ms"


def _benchmark_figures() -> list[tuple[str, str]]:
    """(phrase the README must hold, where its figures come from), computed from ``docs/results/``."""
    import json
    import math

    import numpy as np

    from flipopt.scenario import load_problem_set

    figures = []
    default = _rows("random200-sim-default")
    figures.append((f"{_upright(default)} (95 % interval {_wilson(default)})", "random200-sim-default"))
    robust = {name: _upright(_rows(f"random200-sim-{name}")) for name in ("early5", "late5", "early10", "offset5",
                                                                          "jitter-lag")}
    figures.append((f"release 5 ms early {robust['early5']}, 5 ms late {robust['late5']}, 10 ms early "
                    f"{robust['early10']}; grasp 5 mm off centre {robust['offset5']}; release +-5 ms at random "
                    f"with the arm lagging {robust['jitter-lag']}", "random200-sim-early5 ... -jitter-lag"))
    engines = [r for r in default if r.mujoco_success]
    agree = sum(r.mujoco_success == r.sim_success for r in engines)
    figures.append((f"MuJoCo stands {_upright([replace(r, sim_success=r.mujoco_success) for r in engines])} from the "
                    f"releases PyBullet measured ({sum(r.mujoco_ideal_success == 'true' for r in engines)}/"
                    f"{len(engines)} from the planned ones) and agrees with PyBullet on {agree}/{len(engines)}",
                    "random200-sim-default"))
    half = _rows("random200-sim-half")
    figures.append((f"{_upright(half)} (95 % interval {_wilson(half)})", "random200-sim-half"))
    every = _by_planner(_rows("random200-sim"))
    figures.append((" / ".join(str(sum(r.sim_success == "true" for r in every[p])) for p in ("ik", "ruckig", "opt"))
                    + f" of {len(every['ik'])}", "random200-sim"))
    boxes = ("sugar-box", "potted-meat-can", "pudding-box", "gelatin-box")
    quarter = {o: _upright(_rows(f"random100-sim-{o}")) for o in (*boxes, "tomato-soup-can", "cracker-box")}
    figures.append((", ".join(f"{o.replace('-', ' ')} {quarter[o]}" for o in boxes), "random100-sim-<object>"))
    figures.append((f"tomato soup can (a cylinder) {quarter['tomato-soup-can']}", "random100-sim-tomato-soup-can"))
    panda = [_upright(_rows(f"random200-panda-sim{suffix}")) for suffix in ("", "-half", "-three-quarter")]
    figures.append((f"quarter {panda[0]}, half {panda[1]}, the paper's three-quarter flip {panda[2]}",
                    "random200-panda-sim, -half and -three-quarter"))
    cracker_half = _upright(_rows("random100-sim-half-cracker-box"))
    figures.append((f"the cracker box, the paper's object, {quarter['cracker-box']} (held above its centre; the half "
                    f"flip {cracker_half})", "random100-sim-cracker-box and random100-sim-half-cracker-box"))
    halves = sorted(sum(r.sim_success == "true" for r in _rows(f"random100-sim-half-{o}")) for o in boxes)
    figures.append((f"the half flip: {halves[0]}-{halves[-1]}/100 for the boxes, "
                    f"{_upright(_rows('random100-sim-half-tomato-soup-can'))} for the can",
                    "random100-sim-half-<object>"))
    table1 = _by_planner(_rows("paper-table1-sim"))
    figures.append((", ".join(f"`{p}` {_upright(table1[p])}" for p in ("ik", "ruckig", "opt")), "paper-table1-sim"))
    paper = load_problem_set("paper_table1").paper_success
    figures.append((f"| {sum(paper.values())}/{len(paper)} |", "problems/paper_table1.toml"))
    figures.append((f"| {100 * sum(paper.values()) / len(paper):.0f} % over {len(paper)} poses |",
                    "problems/paper_table1.toml"))
    figures.append((f"{_upright(_rows('axis-aligned-sim'))} / {_upright(_rows('hard-sim'))}",
                    "axis-aligned-sim, hard-sim"))
    planning = _by_planner(_rows("random200-planning"))
    n = len(planning["ik"])
    if all(_solved(planning[p]) == n for p in planning):
        solved = f"{n}/{n} with every planner"
    else:
        solved = ", ".join(f"`{p}` {_solved(planning[p])}/{n}" for p in ("ik", "ruckig", "opt"))
    times = {p: np.array([r.plan_time_s for r in rows if r.solved]) for p, rows in planning.items()}
    figures.append((f"quarter: {solved}, median `ruckig` {_ms(np.median(times['ruckig']))}, "
                    f"`ik` {_ms(np.median(times['ik']))}, `opt` {np.median(times['opt']):.2f} s "
                    f"(p95 {np.percentile(times['opt'], 95):.2f} s)", "random200-planning"))
    planning_half = _by_planner(_rows("random200-planning-half"))
    figures.append(("half: " + ", ".join(f"`{p}` {_solved(planning_half[p])}" for p in ("ik", "opt", "ruckig")),
                    "random200-planning-half"))
    if (RESULTS / "random100-drake").exists():
        drake = _by_planner(_rows("random100-drake"))["drake-kto"]
        figures.append((f"{_solved(drake)}/{len(drake)} planned, {_upright(drake)} upright", "random100-drake"))
        ratios = json.loads((RESULTS / "random100-drake" / "run.json").read_text())["comparator_ratios"]["opt"]
        figures.append((f"`opt` takes {ratios['plan_time_ratio']:.2f}x its plan time for "
                        f"{ratios['duration_ratio']:.2f}x its motion", "random100-drake/run.json"))
    place = _rows("place100-sim")
    stood = [r for r in place if r.sim_success == "true"]
    figures.append((f"{_upright(place)} upright, at rest a median "
                    f"{1000 * np.median([r.landing_error_m for r in stood]):.1f} mm from the target", "place100-sim"))
    told = _rows("random100-sim-com-offset")
    unaware = _rows("random100-sim-cell-com-offset")
    figures.append((f"stood {_upright(told)} planned for it from the true pose", "random100-sim-com-offset"))
    figures.append((f"the plan drops that offset and stood {_upright(unaware)}", "random100-sim-cell-com-offset"))
    wall = json.loads((RESULTS / "random200-sim-default" / "run.json").read_text())["wall_s"]
    figures.append((f"| {wall:.0f} s |", "random200-sim-default/run.json"))

    envelope = json.loads((RESULTS / "envelope" / "envelope.json").read_text())
    full = next(m for m in envelope["margins"] if m["margin"] == 1.0)
    planned = next(m for m in envelope["margins"] if m["margin"] == envelope["planning_margin"])
    three = envelope["flips"]["three-quarter"]
    figures += [
        (f"at most {full['largest_rotation_rad']:.2f} rad ({math.degrees(full['largest_rotation_rad']):.0f} deg)",
         "envelope"),
        (f"three-quarter turn ({three['rotation_rad']:.2f} rad in the air) is about "
         f"{100 * (three['least_rotation_rad'] / planned['largest_rotation_rad'] - 1):.0f} % beyond reach", "envelope"),
    ]
    return figures


def test_readme_benchmark_figures_are_those_of_the_results_files():
    """Every figure of a long run quoted in the README is computed here from the run's own files; when a
    run is made again (``flipopt report --run``), this fails until the README says what the run found."""
    text = _readme()
    missing = [f"{phrase!r} (from {source})" for phrase, source in _benchmark_figures() if phrase not in text]
    assert missing == [], "README.md does not say what docs/results/ holds: " + "; ".join(missing)


def test_readme_robustness_figures_are_those_of_the_study():
    from flipopt.bench.robustness import read_study

    rows = [r for r in read_study(RESULTS / "robustness" / "robustness.csv") if r.row.planner == "ik"]

    def upright(factor, level=None):
        mine = [r for r in rows if r.factor == factor and (level is None or r.level == level)]
        levels = sorted({r.level for r in mine})
        ups = {lv: sum(r.row.sim_success == "true" for r in mine if r.level == lv) for lv in levels}
        return levels, ups, sum(1 for r in mine if r.level == levels[0])

    text = _readme()
    phrases = []
    for factor, phrase, scale in (("perception noise", "{:g}-{:g} mm depth noise", 1e3),
                                  ("friction", "friction {:.1f}-{:.1f}", 1), ("box mass", "mass {:g}-{:g} kg", 1)):
        levels, ups, n = upright(factor)
        low, high = min(ups.values()), max(ups.values())
        counts = f"{low}/{n}" if low == high else f"{low}-{high}/{n}"
        phrases.append(f"{counts} at " + phrase.format(scale * levels[0], scale * levels[-1]))
    phrases[0] = "`ik` " + phrases[0]
    _, grasp, n = upright("grasp offset")
    _, late, _ = upright("late release")
    phrases.append(f"`ik` {grasp[0.005]}/{n} and {grasp[0.01]}/{n} with a grasp 5 and 10 mm off centre, "
                   f"{late[0.005]}/{n} with a release 5 ms late")  # levels in m and s
    missing = [p for p in phrases if p not in text]
    assert missing == [], f"README.md's robustness row does not say what robustness.csv holds: {missing}"


def test_readme_figures_of_the_code_and_other_pages():
    """Figures the README takes from the code's defaults, from a test or from another page."""
    from flipopt.box import Box
    from flipopt.problem import PlanRequest
    from flipopt.scenario import load_scenario
    from flipopt.sim.scene import SimConfig

    text = _readme()
    scenario = load_scenario()
    size = " x ".join(f"{s:.2f}" for s in scenario.box.size)
    request_margin = PlanRequest.__dataclass_fields__["velocity_margin"].default
    perception = (ROOT / "docs" / "perception.md").read_text()
    row = next(line for line in perception.splitlines() if line.startswith("| min-area-rect | all |"))
    position_p95 = float(row.split("|")[4].split("/")[1])
    yaw_p95 = float(row.split("|")[5].split("/")[1])
    phrases = [
        f"a {size} m, {scenario.box.mass:g} kg box lying at x = {scenario.box_pose.x:.2f} m",
        f"| friction | {Box().friction:g} box, {SimConfig().table_friction:g} table |",
        f"planned at {request_margin:g} |",
        f"| {position_p95:.1f} mm, {yaw_p95:.2f} deg",
    ]
    missing = [p for p in phrases if p not in text]
    assert missing == [], f"README.md does not match the code or docs/perception.md: {missing}"
    assert "atol=1e-12" in (ROOT / "tests" / "robot" / "test_symbolic.py").read_text()
    assert "0.05 rad/s" in (ROOT / "tests" / "sim" / "test_harness.py").read_text()


TIMES = ((re.compile(r"planned in \d+ ms"), "planned in N ms"), (re.compile(r"\d+ ms of it"), "N ms of it"),
         (re.compile(r"\d+\.\d+ s of imports"), "T s of imports"),
         (re.compile(r"\d+\.\d+ s \(perception [\d.]+, planning [\d.]+, simulation [\d.]+\)"),
          "T s (perception T, planning T, simulation T)"))
"""The parts of a command's output that are wall-clock times (they vary from run to run)."""


def without_times(text: str) -> str:
    for pattern, placeholder in TIMES:
        text = pattern.sub(placeholder, text)
    return text


def readme_output(command: str) -> str:
    """The README's sample output of ``command``: the code block after ``<!-- output of: command -->``."""
    match = re.search(r"<!-- output of: " + re.escape(command) + r" -->\n```\n(.*?)```", README.read_text(), re.S)
    assert match, f"README.md has no sample output of {command!r}"
    return match.group(1)


def _subcommand_options() -> dict[str, set[str]]:
    import argparse

    from flipopt.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: set(p._option_string_actions) for name, p in sub.choices.items()}


def _readme_commands(page: Path = README) -> list[str]:
    """Every ``flipopt SUBCOMMAND ...`` the README (or ``page``) quotes: in code spans and in shell blocks
    (comments and the ``pip install ... &&`` in front dropped)."""
    text = page.read_text()
    commands = re.findall(r"`(flipopt [^`]+)`", text)
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            line = line.split("#", 1)[0].strip()
            if "flipopt " in line:
                commands.append("flipopt " + line.split("flipopt ", 1)[1])
    return commands


def test_readme_commands_name_real_subcommands_and_options():
    """Each quoted command's subcommand exists and each of its ``--options`` is one of that subcommand's;
    a command with arguments and without placeholders (``[...]``, ``X``, ``DIR``) parses as written."""
    commands = _readme_commands()
    assert any(c.startswith("flipopt demo --out out") for c in commands) and len(commands) > 8
    assert _wrong_commands(commands) == []


def test_quickstart_commands_name_real_subcommands_and_options():
    commands = _readme_commands(ROOT / "docs" / "quickstart.md")
    assert any(c.startswith("flipopt demo --out out") for c in commands) and len(commands) > 5
    assert _wrong_commands(commands) == []


def _wrong_commands(commands: list[str]) -> list[str]:
    from flipopt.cli import build_parser

    options = _subcommand_options()
    wrong = []
    for command in commands:
        words = command.split()
        if len(words) < 2:
            continue
        name = words[1]
        if name not in options:
            wrong.append(f"{command!r}: no subcommand {name!r}")
            continue
        for word in words[2:]:
            flag = word.strip("[]").split("=", 1)[0]
            if flag.startswith("--") and flag not in options[name]:
                wrong.append(f"{command!r}: {name} has no option {flag}")
        if len(words) > 2 and not re.search(r"[\[\]|]|\b[A-Z][A-Z_]+\b", command):
            try:
                build_parser().parse_args(words[1:])
            except SystemExit:
                wrong.append(f"{command!r}: does not parse")
    return wrong


def test_readme_options_in_prose_exist():
    """The ``--options`` the README names outside a command (e.g. ``--workers N``) are some subcommand's."""
    every = set().union(*_subcommand_options().values())
    spans = re.findall(r"`([^`]*--[^`]*)`", README.read_text())
    flags = {f for span in spans for f in re.findall(r"--[a-z][a-z-]*", span)}
    assert flags - every == set(), f"README.md names options no subcommand has: {sorted(flags - every)}"


def test_readme_python_example_runs(tmp_path, monkeypatch):
    """The README's library example, run as written (in a scratch directory: it writes ``out/``)."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert len(blocks) == 1
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], "README.md", "exec"), {})
    assert (tmp_path / "out" / "flip.csv").exists() and (tmp_path / "out" / "flip.json").exists()


def test_results_page_is_what_flipopt_report_writes():
    """``docs/results/README.md`` is generated: regenerate it with ``flipopt report``, never edit its figures."""
    from flipopt.bench.report import write_page

    class Captured(type(Path())):
        text = ""

        def write_text(self, data, *args, **kwargs):
            Captured.text = data
            return len(data)

    page = RESULTS / "README.md"
    write_page(RESULTS, Captured(page))
    assert Captured.text == page.read_text(), "docs/results/README.md differs from what `flipopt report` writes"


def test_no_citation_of_files_outside_the_project():
    """Code and docs cite the project's own pages (``docs/notebook/experiments.md``), not a notes file outside it."""
    outside = "NOTES" + ".md"
    files = [README, *(ROOT / "docs").rglob("*.md"), *(ROOT / "flipopt").rglob("*.py"), *(ROOT / "tests").rglob("*.py")]
    citing = [f.relative_to(ROOT).as_posix() for f in files if outside in f.read_text()]
    assert citing == []


def _page(name: str) -> str:
    return " ".join((ROOT / "docs" / name).read_text().replace("**", "").split())


def test_benchmark_reading_quotes_the_results_files():
    """``docs/benchmark.md`` reads the results in prose; the figures it quotes are those of the runs."""
    default, half = _rows("random200-sim-default"), _rows("random200-sim-half")
    every = _by_planner(_rows("random200-sim"))
    half100 = _by_planner(_rows("random100-sim-half"))
    ups = {p: sum(r.sim_success == "true" for r in rows) for p, rows in every.items()}
    opt_half = half100["opt"]
    phrases = [
        f"{_upright(default).replace('/', ' of ')} random poses (Wilson 95 % interval {_wilson(default)}",
        f"half flip in {_upright(half).replace('/', ' of ')} "
        f"({100 * sum(r.sim_success == 'true' for r in half) / len(half):.1f} %, {_wilson(half)})",
        f"`ik` {ups['ik']}, `ruckig` {ups['ruckig']}, `opt` {ups['opt']}",
        f"axis-aligned boxes {_upright(_rows('axis-aligned-sim'))}, the reach edge {_upright(_rows('hard-sim'))}",
        f"`ik` {_upright(half100['ik'])}, `ruckig` "
        + ("none planned" if _solved(half100["ruckig"]) == 0 else f"{_upright(half100['ruckig'])}")
        + f", `opt` {sum(r.sim_success == 'true' for r in opt_half)} of {_solved(opt_half)}",
    ]
    text = _page("benchmark.md")
    missing = [p for p in phrases if p not in text]
    assert missing == [], f"docs/benchmark.md does not say what docs/results/ holds: {missing}"


def _envelope_prose(envelope: dict) -> list[str]:
    """The envelope's figures as ``docs/planners.md``'s paragraph quotes them."""
    import math

    from flipopt.physics import TURNS_TO_UPRIGHT
    from flipopt.release.condition import RELEASE_ANGLE_BAND_RAD

    full = next(m for m in envelope["margins"] if m["margin"] == 1.0)
    planned = next(m for m in envelope["margins"] if m["margin"] == envelope["planning_margin"])
    joints = sorted(int(b.split()[0].rsplit("_", 1)[1]) for b in full["binding"] if b.endswith("velocity"))
    flips = envelope["flips"]
    three = flips["three-quarter"]
    largest_turn = planned["largest_rotation_rad"] + RELEASE_ANGLE_BAND_RAD + (
        TURNS_TO_UPRIGHT["three-quarter"] - three["rotation_rad"])
    return [
        f"at most {full['largest_rotation_rad']:.2f} rad ({math.degrees(full['largest_rotation_rad']):.0f} deg)",
        f"({planned['largest_rotation_rad']:.2f} rad at the {envelope['planning_margin']:g} planning margin), "
        f"with joints {joints[0]}-{joints[-1]} on their velocity limits",
        f"thrown up at about {full['release_vertical_speed_m_s']:.1f} m/s",
        f"quarter turn ({flips['quarter']['rotation_rad']:.2f} rad in the air",
        f"half turn ({flips['half']['rotation_rad']:.2f} rad",
        f"up to about {math.floor(100 * largest_turn) / 100:.2f} rad to upright",
        f"three-quarter turn ({three['rotation_rad']:.2f} rad in the air) is about "
        f"{100 * (three['least_rotation_rad'] / planned['largest_rotation_rad'] - 1):.0f} % beyond reach",
        f"at its {flips['half']['impact_speed_m_s']:.0f} m/s impact",
    ]


def test_planners_envelope_tables_are_those_of_flipopt_feasibility():
    """``docs/planners.md``'s envelope and named-flip rows, its paragraph on them and its half-flip counts are
    ``docs/results/envelope/envelope.json``'s and ``random200-planning-half``'s."""
    import json
    import math

    envelope = json.loads((RESULTS / "envelope" / "envelope.json").read_text())
    phrases = [f"| {m['margin']:.2f} | {m['largest_rotation_rad']:.3f} rad "
               f"({math.degrees(m['largest_rotation_rad']):.0f} deg) | {m['spin_rad_s']:.2f} rad/s | "
               f"{m['flight_s']:.3f} s | {m['impact_speed_m_s']:.2f} m/s |" for m in envelope["margins"]]
    for f in envelope["flips"].values():
        phrases.append(f"| {f['rotation_rad']:.3f} rad | {f['least_rotation_rad']:.3f} rad | "
                       + ("feasible" if f["feasible"] else "infeasible"))
    quarter = envelope["flips"]["quarter"]
    phrases.append(f"feasible: {quarter['spin_rad_s']:.2f} rad/s, {quarter['flight_s']:.3f} s of flight, "
                   f"{quarter['impact_speed_m_s']:.2f} m/s impact")
    phrases += _envelope_prose(envelope)
    half = _by_planner(_rows("random200-planning-half"))
    phrases.append(f"`ik` plans the half flip on {_solved(half['ik'])}, `opt` on {_solved(half['opt'])} and "
                   f"`ruckig` on {_solved(half['ruckig'])}")
    text = _page("planners.md")
    missing = [p for p in phrases if p not in text]
    assert missing == [], f"docs/planners.md does not say what envelope.json holds: {missing}"


def _relative_links(page: Path) -> list[str]:
    """The relative targets of ``page``'s markdown links and images (web addresses and in-page anchors left out),
    code spans and fenced blocks skipped."""
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    targets = re.findall(r"\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)", text)
    return [t for t in targets if not re.match(r"[a-z]+:", t) and not t.startswith("#")]


PENDING_PAGES = {ROOT / "docs" / "cli.md"}
"""Pages written in parallel on another branch of issue 29 (the CLI reference): linked before they land.
Once a page exists this changes nothing; then drop it from the set."""


def test_every_relative_link_in_the_readme_and_docs_points_to_a_file():
    pages = [README, ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").rglob("*.md"))]
    broken = []
    for page in pages:
        for target in _relative_links(page):
            path = (page.parent / target.split("#", 1)[0]).resolve()
            if not path.exists() and path not in PENDING_PAGES:
                broken.append(f"{page.relative_to(ROOT).as_posix()}: {target}")
    assert broken == [], f"links to files that do not exist: {broken}"
