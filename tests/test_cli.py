"""The command-line entry point."""

from __future__ import annotations

import importlib

import pytest

from hydrocomp import cli


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    for command in ("demo", "swing", "displacement-table", "export-fmu", "cross-check"):
        assert command in out


def test_a_command_whose_package_is_absent_is_left_out(monkeypatch):
    real = importlib.import_module

    def fake(name: str, *args, **kwargs):
        if name.startswith("hydrocomp.library.robust_study"):
            raise ModuleNotFoundError("No module named 'hydrocomp.library.robust_study'",
                                      name="hydrocomp.library.robust_study")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(cli.importlib, "import_module", fake)
    parser = cli.build_parser()
    assert "robust" not in parser.format_help()


def test_a_broken_command_module_is_an_error(monkeypatch):
    real = importlib.import_module

    def fake(name: str, *args, **kwargs):
        if name == "hydrocomp.library.demo":
            raise ModuleNotFoundError("No module named 'numpyy'", name="numpyy")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(cli.importlib, "import_module", fake)
    with pytest.raises(ModuleNotFoundError, match="numpyy"):
        cli.build_parser()
