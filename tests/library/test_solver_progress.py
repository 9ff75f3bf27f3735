"""Progress of IPOPT solves (iterations, objective, infeasibility) and the CLI's --help
defaults.

The progress is checked against IPOPT's own statistics of the same solve
(``solver.stats()["iter_count"]``) and against the optimum of Rosenbrock's function, 0 at
(1, 1); the --help defaults against the parsers' own defaults.
"""

from __future__ import annotations

import argparse
import io
import json
import re

import casadi as ca
import pytest

from hydrocomp import cli
from hydrocomp.library.solver_progress import IpoptProgress, parse_iteration
from hydrocomp.studies.progress import progress_settings
from hydrocomp.validation import DefaultsHelpFormatter


def _rosenbrock(options: dict, constrained: bool = False) -> ca.Function:
    x = ca.SX.sym("x", 2)
    f = (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    nlp = {"x": x, "f": f}
    if constrained:
        nlp["g"] = x[0] + x[1]
    return ca.nlpsol("rosenbrock", "ipopt", nlp,
                     {"print_time": False, "ipopt": {"print_level": 0, **options}})


def test_the_iterations_of_a_solve_are_reported_as_ipopt_counts_them():
    stream = io.StringIO()
    with progress_settings(stream=stream, interval=0.0), \
            IpoptProgress("rosenbrock") as progress:
        solver = _rosenbrock(progress.solver_options())
        solution = solver(x0=[-1.2, 1.0])
    iterations = solver.stats()["iter_count"]
    # one line per iteration 0 .. iter_count, in order
    assert [it.iteration for it in progress.iterations] == list(range(iterations + 1))
    assert progress.runs == 1
    # IPOPT's start: f(-1.2, 1) = 2.2^2 + 100 (1 - 1.44)^2 = 24.2; its end: the optimum 0
    assert progress.iterations[0].objective == pytest.approx(24.2, rel=1e-7)
    assert progress.iterations[-1].objective == pytest.approx(float(solution["f"]), abs=1e-12)
    assert all(it.infeasibility == 0.0 for it in progress.iterations)  # no constraints
    lines = stream.getvalue().splitlines()
    assert len(lines) == iterations + 1
    assert lines[0].startswith("rosenbrock: iteration 0, objective 24.2, infeasibility 0.00e+00")
    assert lines[-1].startswith(f"rosenbrock: iteration {iterations}, objective ")


def test_each_ipopt_run_is_counted_and_the_infeasibility_read():
    stream = io.StringIO()
    with progress_settings(stream=stream, interval=60.0), \
            IpoptProgress("two solves") as progress:
        options = progress.solver_options()
        first = _rosenbrock(options)
        first(x0=[-1.2, 1.0])
        # x0 + x1 >= 3 keeps the start (0, 0) infeasible by 3
        second = _rosenbrock(options, constrained=True)
        second(x0=[0.0, 0.0], lbg=3.0, ubg=ca.inf)
    counts = (first.stats()["iter_count"], second.stats()["iter_count"])
    assert progress.runs == 2
    assert len(progress.iterations) == counts[0] + counts[1] + 2
    second_run = progress.iterations[counts[0] + 1:]
    assert second_run[0].iteration == 0
    assert second_run[0].infeasibility == pytest.approx(3.0, rel=1e-6)
    assert second_run[-1].infeasibility < 1e-8
    lines = stream.getvalue().splitlines()
    # a long interval: the first line of each run and the very last one
    assert len(lines) == 3
    assert "iteration 0 (run 2)" in lines[1]
    assert f"iteration {counts[1]} (run 2)" in lines[2]


def test_quiet_shows_nothing_and_asks_ipopt_for_no_log():
    stream = io.StringIO()
    with progress_settings(stream=stream, quiet=True), IpoptProgress("quiet") as progress:
        assert progress.solver_options() == {}
        _rosenbrock(progress.solver_options())(x0=[-1.2, 1.0])
    assert stream.getvalue() == "" and progress.iterations == []


def test_a_restoration_line_is_read():
    it = parse_iteration("  12r 1.2345678e+02 3.45e-04 1.00e+00  -1.0 2.0e-01    -  "
                         "1.00e+00 1.00e+00f  1")
    assert (it.iteration, it.objective, it.infeasibility, it.restoration) == (
        12, 123.45678, 3.45e-04, True)
    assert parse_iteration("iter    objective    inf_pr   inf_du lg(mu)") is None


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def test_every_option_has_help_and_a_default_in_help():
    formatter = DefaultsHelpFormatter("hydrocomp")
    for name, parser in _subcommands().items():
        for action in parser._actions:
            if not action.option_strings or isinstance(action, argparse._HelpAction):
                continue
            text = formatter._get_help_string(action) or ""
            assert action.help, f"{name} {action.option_strings[-1]} has no help text"
            assert "(default" in text, f"{name} {action.option_strings[-1]}: {text!r}"


@pytest.mark.parametrize("command", ["swing", "optimal-cycle", "demo", "robust",
                                     "displacement-table", "cross-check", "sweep"])
def test_help_shows_the_default_of_out(command, capsys):
    parsers = _subcommands()
    if command not in parsers:
        pytest.skip(f"{command} is not installed here")
    with pytest.raises(SystemExit):
        cli.main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    out = next(a for a in parsers[command]._actions if "--out" in a.option_strings)
    # the --out entry of the options, up to the next option's name
    entry = text.split("options:", 1)[1].split(" --out ", 1)[1]
    entry = re.split(r" --[a-z-]+ [A-Z{]| --[a-z-]+ [a-z(]", entry, maxsplit=1)[0]
    assert "(default" in entry, entry
    if out.default is not None:
        assert f"(default: {out.default})" in entry, entry


def test_optimal_cycle_prints_ipopt_progress(tmp_path, capsys):
    # the shortest horizon: one 0.1 s interval of the control grid; every iteration shown
    with progress_settings(interval=0.0):
        code = cli.main(["optimal-cycle", "--t-end", "0.1", "--dt", "0.1", "--out",
                         str(tmp_path)])
    captured = capsys.readouterr()
    pattern = re.compile(r"^optimal cycle \(velocity, fixed\): iteration (\d+)(?: \(run "
                         r"(\d+)\))?, objective ([^,]+), infeasibility ([^,]+), elapsed")
    found = [m for m in map(pattern.match, captured.err.splitlines()) if m]
    assert found, captured.err
    assert found[0].group(1) == "0" and found[0].group(2) is None
    last_of_run: dict[int, int] = {}
    for m in found:
        last_of_run[int(m.group(2) or 1)] = int(m.group(1))
    summary = json.loads(captured.out[captured.out.index("{"):captured.out.rindex("}") + 1])
    assert code == 0, captured.err
    # IPOPT's own count, summed over its runs, is the summary's
    assert sum(last_of_run.values()) == summary["ipopt_iterations"]
    assert float(found[-1].group(4)) < 1e-6  # the optimum is feasible


def test_an_optimal_cycle_grid_that_misses_the_band_grid_is_one_line_before_any_run(capsys):
    # 0.5 s does not divide the 0.1 s grid the PID's controls are held on
    assert cli.main(["optimal-cycle", "--t-end", "1", "--dt", "0.5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["hydrocomp optimal-cycle: error: optimal cycle: dt = 0.5 s does not "
                   "divide the band grid 0.1 s on which the PID's controls are held (the "
                   "start point); choose a dt that does, or band_dt = dt"]
