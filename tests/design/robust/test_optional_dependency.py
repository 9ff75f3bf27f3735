"""Without python-control or slycot the robust feature says which extra to install; the
rest of hydrocomp does not need them."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hydrocomp.design.robust import EXTRA_HINT, require_control


@pytest.mark.parametrize("module", ["control", "slycot"])
def test_missing_module_names_the_extra(monkeypatch, module):
    monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(ImportError, match=r"pip install 'hydrocomp\[robust\]'"):
        require_control()


def test_feature_functions_raise_the_same_error(monkeypatch):
    import numpy as np

    from hydrocomp.design.robust.synthesis import DESIGN_SPEC
    from hydrocomp.design.robust.uncertainty import fit_magnitude_bound

    monkeypatch.setitem(sys.modules, "control", None)
    with pytest.raises(ImportError, match="hydrocomp\\[robust\\]"):
        DESIGN_SPEC.weight()
    with pytest.raises(ImportError, match="hydrocomp\\[robust\\]"):
        fit_magnitude_bound(np.logspace(0, 1, 5), np.ones(5))


def test_package_imports_without_control():
    code = (
        "import sys\n"
        "sys.modules['control'] = None\n"
        "sys.modules['slycot'] = None\n"
        "import hydrocomp, hydrocomp.library.excavator, hydrocomp.library.robust_study\n"
        "try:\n"
        "    hydrocomp.library.robust_study.run_robust_study('unused')\n"
        "except ImportError as exc:\n"
        "    print(exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert EXTRA_HINT in out.stdout
