"""Optimal control of a compiled model: the semi-explicit DAE optimized directly.

`optimal_control(model, t_grid, controls=..., objective=..., constraints=...)` chooses some of
the model's inputs on a time grid so as to minimize an objective built from named variables,
subject to path constraints on named variables, and solves the problem with IPOPT
(`casadi.nlpsol`, exact first derivatives; the second, exact or projected per interval).

Transcription (``method="collocation"``, the default): on every grid interval the
differential states are polynomials through Radau points of the chosen degree (stiffly
accurate, so a stiff hydraulic capacitance on a coarse grid is no trouble), the algebraic
equations hold at every collocation point, and the interval equations are one CasADi
Function mapped over all intervals. The Hessian of the Lagrangian is assembled the same way
(`OptimalControlProblem.interval_hessian`): one interval's Hessian, compiled to C on long
grids, mapped, and summed into the global pattern; by default (`DEFAULT_HESSIAN`) the
solve begins with every block projected onto the positive semidefinite matrices. Sharp
component laws give the exact blocks strong negative curvature, against which IPOPT's own
remedy (a multiple of the identity added to the whole matrix) makes every step tiny; the
projection acts where the curvature is. The optimality conditions tested stay exact
(`HESSIANS` lists the choices). States
that nothing else depends on (energy integrals, an angle) are *quadratures*: they are not
decision variables but sums of the collocation quadrature over the intervals, so a model
with ten energy accounts costs no more than one without them.

``method="single_shooting"`` integrates the model with SUNDIALS over each interval (the
controls are then the only decision variables, and IPOPT uses a limited-memory Hessian); it
is the baseline the collocation solve is measured against.

Other inputs follow their given values (a constant, a callable of time or a `TimeTable`),
time tables inside the model theirs. A table's breakpoint should lie on the grid (a held
step in the middle of an interval is smeared over it); one that does not is warned about.

The model's parameters, the initial states, the other inputs' and the references'
segments and the grid's time offset are parameters of the NLP, not constants in it: one
solver serves a re-solve with other parameter values (`solve(parameters=...)`), a
`continuation` through neighbouring problems, and a horizon moved along in time (`shift`,
the receding horizon of `hydrocomp.mpc`). `replay` integrates given controls with SUNDIALS,
independently of the transcription: the check that a transcribed optimum is what the model
does with its controls, and the feasible start a bound is compared with.
`OptimalControlProblem.local_errors` integrates each interval on its own from the optimum's
state, which says where the grid is too coarse, and `refine_grid` cuts those intervals: a
mesh refinement, solved again from the coarser optimum.

Infeasibility and non-convergence raise `OptimalControlError`, which names the constraints
violated and the times where they are violated, and carries the result at the best iterate:
for an infeasible problem the trajectory that satisfies the model equations exactly and
violates the path constraints least (an elastic re-solve, L1 penalty), otherwise the
iterate of least constraint violation that IPOPT visited.

The package, by what changes for different reasons: `terms` (the controls, objective terms
and constraints a problem is stated in), `statement` (their validation and the scaled
point expressions), `transcription` (collocation and single shooting into one NLP),
`hessian` (the interval-assembled Hessian), `solve` (IPOPT, its phases, warm starts, the
elastic re-solve and the result's account), `result` (the result, the error, `replay` and
`refine_grid`) and `problem` (the public `OptimalControlProblem` and `optimal_control`).
"""

from .hessian import COMPILE_FROM_INTERVALS
from .hessian import _assemble_blocks as _assemble_blocks
from .hessian import _compiled as _compiled
from .hessian import _positive_definite as _positive_definite
from .hessian import _ProjectedHessian as _ProjectedHessian
from .problem import OptimalControlProblem, optimal_control
from .result import (
    OptimalControlError,
    OptimalControlResult,
    Violation,
    control_nodes,
    refine_grid,
    replay,
)
from .solve import DEFAULT_HESSIAN, HESSIANS, PHASE_TOL, WARM_START
from .solve import _Tracker as _Tracker
from .terms import (
    Bound,
    Constraint,
    Control,
    Final,
    Integral,
    Objective,
    Path,
    PointConstraint,
    Signal,
)
from .terms import _bound_on_grid as _bound_on_grid
from .terms import _segments as _segments

__all__ = [
    "COMPILE_FROM_INTERVALS", "DEFAULT_HESSIAN", "HESSIANS", "PHASE_TOL", "WARM_START",
    "Bound", "Constraint", "Control", "Final", "Integral", "Objective", "OptimalControlError",
    "OptimalControlProblem", "OptimalControlResult", "Path", "PointConstraint", "Signal",
    "Violation", "control_nodes", "optimal_control", "refine_grid", "replay",
]
