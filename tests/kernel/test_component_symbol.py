"""`Component.symbol`: the symbols of variables, parameters and port variables by name, and an
unknown name answered with every name the component has."""

from __future__ import annotations

import pytest

from hydrocomp.components import Inertia


def test_symbol_by_name_and_the_error_lists_every_name():
    shaft = Inertia("shaft")
    assert [str(shaft.symbol(n)) for n in ("w", "J", "flange_a.tau")] == ["w", "J",
                                                                         "flange_a.tau"]
    with pytest.raises(KeyError) as err:
        shaft.symbol("omega")
    assert str(err.value) == ("\"Inertia 'shaft' has no variable 'omega'; it has ['J', "
                              "'flange_a.tau', 'flange_a.w', 'flange_b.tau', 'flange_b.w', "
                              "'w']\"")
