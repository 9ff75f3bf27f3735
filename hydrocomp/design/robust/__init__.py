"""Robust control design (thesis chapter 4): uncertainty, H-infinity synthesis, mu analysis.

- `uncertainty`: a set of perturbed linear plants and its nominal plant, the multiplicative
  and additive error magnitudes l_I(w), l_A(w) and stable minimum-phase weights bounding them.
- `synthesis`: performance and control weights (Table 5), the generalized plants of
  eqs 4.9-4.10, H-infinity synthesis and DC-gain-matched order reduction.
- `analysis`: nominal stability, nominal and robust performance, robust stability over
  frequency (Figs 29-31).

The swing drive's perturbed plants are built in `hydrocomp.library.swing_plants`, and the
``hydrocomp robust`` study (four designs, their analysis, the reduced velocity controller in
the nonlinear work cycle against the PID) in `hydrocomp.library.robust_study`.

This feature needs python-control and slycot (``pip install 'hydrocomp[robust]'``); they are
imported only when a function of this package runs, so the rest of hydrocomp works without
them.
"""

from __future__ import annotations

from types import ModuleType

EXTRA_HINT = "pip install 'hydrocomp[robust]'"


def require_control() -> ModuleType:
    """python-control, after checking that slycot (its H-infinity and reduction routines)
    is importable too.

    Raises:
        ImportError: naming the ``robust`` extra when either package is missing.
    """
    try:
        import control
        import slycot  # noqa: F401  (hinfsyn and the reductions call into it)
    except ImportError as exc:
        missing = getattr(exc, "name", None) or "python-control/slycot"
        raise ImportError(
            f"hydrocomp.design.robust needs python-control and slycot ({missing} is missing): "
            f"{EXTRA_HINT}", name=missing) from exc
    return control


__all__ = ["EXTRA_HINT", "require_control"]
