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


@pytest.mark.parametrize("where, problem", [
    ("folder", "is a folder; give a file name inside it"),
    ("under_a_file", "is a file, not a folder"),
    ("unwritable", "cannot write in /proc"),
])
def test_export_to_a_place_that_cannot_be_written_is_one_line_and_exit_2(tmp_path, capsys,
                                                                         where, problem):
    (tmp_path / "notes.txt").write_text("not a folder")
    target = {"folder": tmp_path, "under_a_file": tmp_path / "notes.txt" / "x.fmu",
              "unwritable": "/proc/hydrocomp/x.fmu"}[where]
    code = cli.main(["export-fmu", "hydrocomp.library.excavator:swing_plant", "-o",
                     str(target)])
    err = capsys.readouterr().err
    assert code == 2
    assert problem in err and str(target) in err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]  # no .part left


@pytest.mark.parametrize("option, value, words", [
    ("--stop-time", "-5", ["--stop-time [s] must be > 0", "-5"]),
    ("--tolerance", "0", ["--tolerance must be > 0", "0"]),
    ("--max-step", "nan", ["--max-step [s] must be finite", "nan"]),
])
def test_export_refuses_a_bad_number_naming_the_option(capsys, option, value, words):
    with pytest.raises(SystemExit) as info:
        cli.main(["export-fmu", "hydrocomp.library.excavator:swing_plant", "x.fmu",
                  option, value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    for word in words:
        assert word in err, err


def test_a_bad_factory_is_one_line_and_exit_2(tmp_path, capsys):
    code = cli.main(["export-fmu", "hydrocomp.library.nowhere:plant", str(tmp_path / "x.fmu")])
    err = capsys.readouterr().err
    assert code == 2 and "cannot import 'hydrocomp.library.nowhere'" in err
    assert "Traceback" not in err


def test_an_output_folder_that_is_a_file_is_refused_before_running(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("not a folder")
    with pytest.raises(SystemExit) as info:
        cli.main(["swing", "--out", str(tmp_path / "notes.txt")])
    assert info.value.code == 2
    assert "notes.txt is a file, not a folder" in capsys.readouterr().err
