"""The robust-design tests need python-control and slycot (the ``robust`` extra)."""

import pytest

pytest.importorskip("control")
pytest.importorskip("slycot")
