"""``hydrocomp export-fmu``: a model from an import path to a validated FMU."""

from __future__ import annotations

import fmpy
from fmpy.validation import validate_fmu

from hydrocomp.cli import main
from hydrocomp.fmu import export_fmu_cli


def test_cli_exports_a_factory_model(tmp_path, capsys):
    path = tmp_path / "swing.fmu"
    code = main(["export-fmu", "hydrocomp.library.excavator:swing_plant", "-o", str(path),
                 "--kind", "cs", "--fmi-version", "3.0", "--start", "hose.p=1e7",
                 "--tolerance", "1e-7"])
    assert code == 0, capsys.readouterr().err
    assert "wrote" in capsys.readouterr().out
    assert validate_fmu(str(path)) == []
    variables = {v.name: v for v in fmpy.read_model_description(str(path)).modelVariables}
    assert float(variables["hose.p"].start) == 1e7
    assert float(variables["cosim.tolerance"].start) == 1e-7


def test_cli_reports_errors_in_the_users_words(tmp_path, capsys):
    assert export_fmu_cli(["hydrocomp.library.excavator:no_such_plant",
                           "-o", str(tmp_path / "x.fmu")]) == 2
    assert "has no attribute 'no_such_plant'" in capsys.readouterr().err
    assert export_fmu_cli(["hydrocomp.library.excavator"]) == 2
    assert "package.module:factory" in capsys.readouterr().err
    assert export_fmu_cli(["hydrocomp.library.excavator:swing_plant", "--start", "hose.q=1",
                           "-o", str(tmp_path / "x.fmu")]) == 2
    assert "start_values name no state, input or parameter" in capsys.readouterr().err
