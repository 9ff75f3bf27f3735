"""Units as data: parsing, dimensional checks and conversion to SI, with pint.

Unit strings follow the FMI/UCUM habit the components use: ``"m3/s"``, ``"N.m"``,
``"kg.m2"``, ``"m3/(s.Pa)"`` (a dot multiplies, a trailing integer is an exponent). An empty
unit means *unspecified* (a generic signal block such as a gain or a PID): it is compatible
with every unit and nothing is converted. ``"1"`` means dimensionless.

A value typed by a user may be a bare number (SI, taken as is), a string with a unit
(``"2000 rpm"``, ``"350 bar"``) or a pint ``Quantity`` of any registry; `to_si` converts it to
the declared unit or raises `UnitError` naming where it came from.
"""

from __future__ import annotations

import math
import re
from functools import cache
from typing import Any

import pint

from .errors import UnitError

__all__ = ["COMMON_SLIPS", "UnitError", "UnitSlipWarning", "UnspecifiedUnitWarning",
           "base_unit_exponents", "check_display_unit", "check_unit", "compatible",
           "dimension_text", "display_conversion", "is_bare_number",
           "registry", "slip_suggestions", "to_si", "unit_text", "user_stacklevel"]

_EXPONENT = re.compile(r"\b([A-Za-z_]+)(-?\d+)\b")
_DOT = re.compile(r"(?<=[A-Za-z0-9)])\.(?=[A-Za-z(])")


def _pint_syntax(text: str) -> str:
    """``"kg.m2"`` -> ``"kg*m**2"``: the FMI/UCUM spelling in pint's grammar."""
    return _DOT.sub("*", _EXPONENT.sub(r"\1**\2", text))


registry = pint.UnitRegistry(autoconvert_offset_to_baseunit=True,
                             preprocessors=[_pint_syntax])
registry.define("rev = revolution")  # displacements are written per revolution: "cm3/rev"


@cache
def _parse(unit: str) -> pint.Unit:
    return registry.Unit(unit)


def check_unit(unit: str, where: str) -> None:
    """Raise `UnitError` unless `unit` is empty or a unit pint knows."""
    if not unit:
        return
    try:
        _parse(unit)
    except (pint.errors.PintError, AttributeError, TypeError, ValueError, SyntaxError) as exc:
        raise UnitError(f"{where}: unknown unit {unit!r} ({exc})") from None


def compatible(a: str, b: str) -> bool:
    """Whether two declared units have the same dimension (an empty unit matches any)."""
    if not a or not b:
        return True
    return _parse(a).dimensionality == _parse(b).dimensionality


def dimension_text(unit: str) -> str:
    """The dimension of `unit` for messages, e.g. ``"1 / [time]"``."""
    if not unit:
        return "unspecified"
    dim = _parse(unit).dimensionality
    return str(dim) if dim else "dimensionless"


def unit_text(unit: str) -> str:
    """`unit` as written in messages: ``[rad/s]``, ``[1]``, ``[unspecified]``."""
    return f"[{unit}]" if unit else "[unspecified]"


def _as_quantity(value: Any) -> pint.Quantity | None:
    """A pint quantity for a string with a unit or a Quantity (of any registry), else None."""
    if isinstance(value, pint.Quantity):
        if value._REGISTRY is registry:
            return value
        return registry.Quantity(value.magnitude, str(value.units))
    if isinstance(value, str):
        try:
            quantity = registry.Quantity(value.strip())
        except (pint.errors.PintError, AttributeError, TypeError, ValueError,
                SyntaxError) as exc:
            raise UnitError(f"cannot read {value!r} as a number with a unit ({exc})") from None
        if not isinstance(quantity, pint.Quantity):
            return registry.Quantity(float(quantity))
        return quantity
    return None


def to_si(value: Any, unit: str, where: str) -> Any:
    """`value` in the declared `unit`: a bare number (or array) is returned as is (it is SI
    already); a string such as ``"350 bar"`` or a pint Quantity is converted. A quantity with
    the wrong dimension raises `UnitError` naming `where` and both units."""
    try:
        quantity = _as_quantity(value)
    except UnitError as exc:
        raise UnitError(f"{where}: {exc}") from None
    if quantity is None:
        return value
    if quantity.unitless and quantity.units == registry.dimensionless and not (
            isinstance(value, pint.Quantity)):
        return quantity.magnitude  # a number written as a string: SI, as a bare number
    if not unit:
        raise UnitError(
            f"{where}: {value!s} has a unit but the declared unit is unspecified; give a "
            f"bare number")
    try:
        return quantity.to(_parse(unit)).magnitude
    except pint.errors.DimensionalityError:
        raise UnitError(
            f"{where}: {value!s} [{quantity.units:~}] cannot be converted to the declared "
            f"unit [{unit}] ({dimension_text(str(quantity.units))} is not "
            f"{dimension_text(unit)})") from None


class UnitSlipWarning(UserWarning):
    """A bare number implausible in its SI unit but plausible in a common engineering unit
    (``speed=2000`` [rad/s], most likely meant as ``"2000 rpm"``). Give the value with its
    unit (``"2000 rpm"`` or ``"2000 rad/s"``) to say which one is meant."""


class UnspecifiedUnitWarning(UserWarning):
    """A signal without a declared unit (a generic block's output) drives an input with a
    physical unit: its value is taken in that unit as it is."""


#: The engineering units a bare SI number is most often a slip from, by SI unit: a speed
#: typed in rpm, a displacement in cm^3/rev, a pressure in bar or MPa, ... `Parameter` tries
#: these unless it declares its own (`Parameter(..., slips=...)`).
COMMON_SLIPS: dict[str, tuple[str, ...]] = {
    "rad/s": ("rpm",),
    "m3/rad": ("cm3/rev",),
    "Pa": ("bar", "MPa"),
    "m3/s": ("L/min",),
    "Pa.s": ("cP",),
    "m": ("mm",),
    "m2": ("mm2",),
    "m3": ("L",),
    "rad": ("deg",),
}


def is_bare_number(value: Any) -> bool:
    """Whether `value` is a plain number (no unit given): not a string, not a quantity."""
    return not isinstance(value, (str, bytes, pint.Quantity)) and _real(value) is not None


def _real(value: Any) -> float | None:
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def slip_suggestions(value: float, unit: str, typical: tuple[float, float],
                     slips: tuple[str, ...]) -> list[tuple[str, float]]:
    """The units of `slips` in which the bare number `value` (read in `unit`) would lie in
    the `typical` range [SI] while it does not: [(unit, value in `unit`), ...]. Empty when
    `value` is typical, zero or not finite (a zero reads the same in every unit)."""
    low, high = typical
    if not math.isfinite(value) or value == 0 or low <= value <= high:
        return []
    found = []
    for slip in slips:
        converted = float(registry.Quantity(value, _parse(slip)).to(_parse(unit)).magnitude)
        if low <= converted <= high:
            found.append((slip, converted))
    return found


def user_stacklevel() -> int:
    """The `stacklevel` for `warnings.warn` that points at the first frame outside this
    package (the user's line that built the component or made the connection)."""
    import os
    import sys

    package = os.path.dirname(os.path.abspath(__file__)) + os.sep
    frame, level = sys._getframe(1), 1
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(package):
        frame, level = frame.f_back, level + 1
    return level


def si_unit_of(value: Any) -> tuple[Any, str]:
    """A quantity in SI base units and that unit's text, for values without a declared unit
    (time tables); a bare number gives itself and ``""``."""
    quantity = _as_quantity(value)
    if quantity is None or (quantity.unitless and not isinstance(value, pint.Quantity)):
        return (value if quantity is None else quantity.magnitude), ""
    base = quantity.to_base_units()
    return base.magnitude, f"{base.units:~C}" if not base.unitless else "1"


#: FMI 2.0/3.0 BaseUnit attributes and the pint dimension each stands for.
_FMI_BASE = {"kg": "[mass]", "m": "[length]", "s": "[time]", "A": "[current]",
             "K": "[temperature]", "mol": "[substance]", "cd": "[luminosity]"}


def base_unit_exponents(unit: str) -> tuple[dict[str, int], float]:
    """The FMI ``<BaseUnit>`` of `unit`: exponents of kg, m, s, A, K, mol, cd, rad and the
    factor to SI, e.g. ``"N.m"`` -> ({"kg": 1, "m": 2, "s": -2}, 1.0)."""
    check_unit(unit, "FMI unit definition")
    quantity = (1.0 * _parse(unit)).to_base_units()
    exponents = {}
    for name, dim in _FMI_BASE.items():
        power = quantity.dimensionality.get(dim, 0)
        if power:
            exponents[name] = int(power)
    radians = quantity.units._units.get("radian", 0)
    if radians:
        exponents["rad"] = int(radians)
    factor = float(quantity.magnitude)
    return exponents, (1.0 if math.isclose(factor, 1.0, rel_tol=1e-15) else factor)


def convert(values: Any, unit: str, display: str, where: str) -> Any:
    """`values` in the declared `unit`, expressed in the unit `display` ("rpm", "MPa")."""
    check_unit(display, where)
    if not unit:
        raise UnitError(f"{where}: the unit is unspecified, it cannot be shown in [{display}]")
    try:
        return registry.Quantity(values, _parse(unit)).to(_parse(display)).magnitude
    except pint.errors.DimensionalityError:
        raise UnitError(f"{where}: [{unit}] cannot be shown in [{display}] "
                        f"({dimension_text(unit)} is not {dimension_text(display)})") from None


def check_display_unit(unit: str, display: str, where: str) -> None:
    """Raise `UnitError` unless `display` ("rpm", "bar") can show values of `unit`: a unit
    pint knows, of the same dimension, and `unit` itself specified. Empty `display`: none."""
    if not display:
        return
    check_unit(display, f"{where}: display unit")
    check_unit(unit, where)
    if not unit:
        raise UnitError(f"{where}: display unit [{display}] given but the unit is unspecified")
    if not compatible(unit, display):
        raise UnitError(f"{where}: display unit [{display}] cannot show [{unit}] "
                        f"({dimension_text(display)} is not {dimension_text(unit)})")


def display_conversion(unit: str, display: str) -> tuple[float, float]:
    """(factor, offset) with value[display] = factor * value[unit] + offset, as pint converts
    (the FMI ``<DisplayUnit factor offset>``): ``("rad/s", "rpm")`` -> (9.549..., 0.0),
    ``("K", "degC")`` -> (1.0, -273.15)."""
    check_display_unit(unit, display, "display_conversion")
    zero = float(registry.Quantity(0.0, _parse(unit)).to(_parse(display)).magnitude)
    one = float(registry.Quantity(1.0, _parse(unit)).to(_parse(display)).magnitude)
    return one - zero, zero
