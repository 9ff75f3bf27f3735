# One module on purpose: the structural stage (aliases, matching, index reduction, block
# solve) hands its intermediate tables from step to step; flattening lives in flatten.py.
"""Flattening and compilation: from a component hierarchy to CasADi functions.

`compile(system)` runs the structural stage once:

1. **Flatten**: collect the variables, parameters and equations of every component with
   hierarchical names, and generate the connection equations (potentials equal, flows sum to
   zero, unconnected flows zero; signal values equal, undriven signals become inputs).
2. **Eliminate aliases**: ``a = b``, ``a = -b`` and ``a = 0`` are substituted away.
3. **Check structure**: equations against unknowns with a maximum matching; an unbalanced or
   structurally singular system raises `StructuralError` listing what is unmatched.
4. **Reduce the index** (Pantelides, dummy derivatives) when constraints couple states.
5. **Causalize**: block-triangular order; scalar blocks linear in their unknown are solved
   explicitly, the rest stays as algebraic equations. A circuit without algebraic loops
   becomes an ODE.

The result is a `Model` holding the semi-explicit DAE ``x' = f(t,x,z,u,p)``,
``0 = g(t,x,z,u,p)`` and the outputs ``y = h(t,x,z,u,p)`` as SX expressions and Functions.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from . import structure
from .component import (
    Component,
    Equation,
    TimeTable,
    Variable,
    der,
    derivative_symbol,
    register_compiler,
    time,
)
from .errors import StructuralError
from .flatten import VariableInfo, flatten


# ------------------------------------------------------------------------------- the model
@dataclass
class CompileReport:
    """What the structural stage did, for inspection and tests."""

    n_equations: int = 0
    n_aliases: int = 0
    n_constants: int = 0
    differentiated_equations: list[str] = field(default_factory=list)
    dummy_derivatives: list[str] = field(default_factory=list)
    n_explicit: int = 0
    algebraic_blocks: list[list[str]] = field(default_factory=list)


def jit_options(optimization: str = "-O2") -> dict[str, Any]:
    """CasADi options that generate a Function as C and compile it with the system's C
    compiler (the "shell" importer), its temporary files in the system's temporary folder."""
    return {"jit": True, "compiler": "shell",
            "jit_options": {"flags": [optimization], "verbose": False,
                            "directory": tempfile.gettempdir() + os.sep}}



class Model:
    """A compiled system: the semi-explicit DAE and everything needed to simulate or export it.

    Attributes:
        t, x, z, u, p: SX column vectors of time, states, algebraic variables, inputs and
            parameters.
        ode, alg, y: SX expressions of the state derivatives, the algebraic residuals and the
            outputs.
        state_names, algebraic_names, input_names, output_names, parameter_names: names.
        x0, z0, u0, p0: start values and parameter values.
        tables, table_u: the time tables used inside components (`TimeTable` objects) and
            the symbols that stand for their values in the expressions; `closed_form`
            replaces them by functions of t, and each table's `breakpoints` are the times at
            which an integrator should restart.
        report: a `CompileReport` of the structural stage.
    """

    def __init__(self, name: str, *, x: list[ca.SX], z: list[ca.SX], u: list[ca.SX],
                 p: list[ca.SX], ode: list[ca.SX], alg: list[ca.SX],
                 observed: dict[str, ca.SX], infos: dict[str, VariableInfo],
                 state_names: list[str], algebraic_names: list[str], input_names: list[str],
                 output_names: list[str], parameter_names: list[str],
                 tables: list[tuple[ca.SX, TimeTable]], parameter_decls: dict[str, object],
                 report: CompileReport,
                 aliases: dict[str, tuple[str, float]] | None = None) -> None:
        self.name = name
        #: Variables eliminated as ``a = sign * b`` of a state or algebraic variable b:
        #: ``{a: (b, sign)}``; `initial` accepts them by name.
        self.aliases = dict(aliases or {})
        #: Start values given on variables that are not states after index reduction, by
        #: name, which the states' start values are made to reproduce
        #: (`consistent_starts`); the states with a given start, held while doing so.
        self.start_constraints: dict[str, float] = {}
        self.start_held: list[str] = []
        self.t = time
        self.x = ca.vertcat(*x) if x else ca.SX(0, 1)
        self.z = ca.vertcat(*z) if z else ca.SX(0, 1)
        self.u = ca.vertcat(*u) if u else ca.SX(0, 1)
        self.p = ca.vertcat(*p) if p else ca.SX(0, 1)
        self.table_u = ca.vertcat(*[s for s, _ in tables]) if tables else ca.SX(0, 1)
        self.tables = [tb for _, tb in tables]
        self.ode = ca.vertcat(*ode) if ode else ca.SX(0, 1)
        self.alg = ca.vertcat(*alg) if alg else ca.SX(0, 1)
        self.state_names = state_names
        self.algebraic_names = algebraic_names
        self.input_names = input_names
        self.output_names = output_names
        self.parameter_names = parameter_names
        self.observable_names = list(observed)
        self._observed = observed
        self.y = ca.vertcat(*[observed[n] for n in output_names]) if output_names \
            else ca.SX(0, 1)
        self._infos = infos
        self._parameter_decls = parameter_decls
        self.report = report
        self.x0 = np.array([infos[n].start for n in state_names], dtype=float)
        self.z0 = np.array([infos[n].start for n in algebraic_names], dtype=float)
        self.u0 = np.array([infos[n].start for n in input_names], dtype=float)
        self.p0 = np.array([infos[n].start for n in parameter_names], dtype=float)

    # -------------------------------------------------------------------- metadata
    def info(self, name: str) -> VariableInfo:
        try:
            return self._infos[name]
        except KeyError:
            raise KeyError(self._unknown(name)) from None

    def _unknown(self, name: str) -> str:
        import difflib

        close = difflib.get_close_matches(name, self.observable_names + self.parameter_names,
                                          n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        return f"model {self.name!r} has no variable or parameter {name!r}{hint}"

    @property
    def nx(self) -> int:
        return self.x.numel()

    @property
    def nz(self) -> int:
        return self.z.numel()

    @property
    def nu(self) -> int:
        return self.u.numel()

    @property
    def n_parameters(self) -> int:
        return self.p.numel()

    @property
    def is_ode(self) -> bool:
        return self.nz == 0

    def parameter_vector(self, overrides: dict[str, float] | None = None) -> np.ndarray:
        """Parameter values with `overrides` applied and validated against their ranges."""
        values = self.p0.copy()
        for key, value in (overrides or {}).items():
            if key not in self.parameter_names:
                raise KeyError(self._unknown(key).replace("variable or parameter",
                                                          "parameter"))
            idx = self.parameter_names.index(key)
            decl = self._parameter_decls[key]
            values[idx] = decl.validate(value, f"parameter override {key!r}")
        return values

    def initial_values(self, initial: dict[str, float] | None = None,
                       p: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Start values of the states and guesses of the algebraic variables, with `initial`
        (by name) applied. A variable the connections made an alias of a state (``a = +-b``,
        see `aliases`) sets that state; two names of one variable with different values
        raise ValueError, an unknown name KeyError.

        With parameters `p` other than the defaults, the start values given on variables
        that are not states (`start_constraints`) are made to hold again at `p`, unless
        `initial` sets a state: start values given by name replace the components'."""
        x0, z0 = self.x0.copy(), self.z0.copy()
        names = {self.aliases.get(n, (n, 1.0))[0] for n in (initial or {})}
        if (p is not None and self.start_constraints and not names & set(self.state_names)
                and not np.array_equal(np.asarray(p, dtype=float).ravel(), self.p0)):
            x0, z0 = self.consistent_starts(x0, z0, np.asarray(p, dtype=float).ravel())
        given: dict[str, tuple[str, float]] = {}  # variable -> (name given, value)
        for name, value in (initial or {}).items():
            key = name
            if name in self.aliases:
                # name = sign * key, so key = sign * name (sign is +-1).
                key, sign = self.aliases[name]
                value = sign * float(value)
            if key in given and given[key][1] != float(value):
                raise ValueError(f"initial: {given[key][0]!r} = {given[key][1]!r} and {name!r} "
                                 f"(= {value!r} as {key!r}) are one variable of {self.name!r} "
                                 f"after connection; give one of them")
            given[key] = (name, float(value))
            if key in self.state_names:
                x0[self.state_names.index(key)] = float(value)
            elif key in self.algebraic_names:
                z0[self.algebraic_names.index(key)] = float(value)
            else:
                raise KeyError(f"initial: {key!r} is not a state or algebraic variable of "
                               f"{self.name!r}; states are {self.state_names}")
        return x0, z0

    def consistent_starts(self, x0: np.ndarray, z0: np.ndarray, p: np.ndarray,
                          held: list[str] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """`x0`, `z0` moved so that each variable of `start_constraints` (a start value
        given on a variable index reduction did not keep as a state) has its value at
        t = 0 with parameters `p`, by least squares from `x0` with the states in `held`
        (default `start_held`) fixed; the algebraic variables join when the constrained
        variables depend on them. Raises `StructuralError` when the values cannot all
        hold."""
        pending = self.start_constraints
        if not pending:
            return x0, z0
        held = self.start_held if held is None else held
        names = list(pending)
        targets = np.array([pending[n] for n in names])
        exprs = ca.vertcat(*[self.expression(n) for n in names])
        with_z = self.nz > 0 and ca.depends_on(exprs, self.z)
        rows = [exprs - ca.DM(targets)]
        if with_z:
            rows.append(self.alg)
        rows += [self.x[self.state_names.index(n)] - float(x0[self.state_names.index(n)])
                 for n in held]
        tables = (ca.DM([float(tb(0.0)) for tb in self.tables]) if self.tables
                  else ca.DM(0, 1))
        r = ca.substitute(ca.vertcat(*rows), ca.vertcat(self.u, self.table_u, self.p, self.t),
                          ca.vertcat(ca.DM(self.u0), tables, ca.DM(p), 0.0))
        w = ca.vertcat(self.x, self.z) if with_z else self.x
        names_w = self.state_names + (self.algebraic_names if with_z else [])
        scale = np.array([self.info(n).nominal or 1.0 for n in names_w])
        f = ca.Function("starts", [w], [r, ca.jacobian(r, w)])
        value = np.concatenate([x0, z0]) if with_z else np.array(x0, dtype=float)
        for _ in range(30):
            res, jac = (np.array(v, dtype=float) for v in f(value))
            step = np.linalg.lstsq(jac * scale, -res.ravel(), rcond=None)[0] * scale
            value = value + step
            if np.all(np.abs(step) <= 1e-13 * (np.abs(value) + scale)):
                break
        res = np.array(f(value)[0], dtype=float).ravel()
        off = np.abs(res[:len(names)]) > 1e-9 * (np.abs(targets) + 1.0)
        if not np.all(np.isfinite(res)) or np.any(off) or (
                with_z and np.any(np.abs(res[len(names):len(names) + self.nz]) > 1e-6)):
            text = ", ".join(f"{n} = {pending[n]!r}" for n in names)
            raise StructuralError(
                f"the start values {text} cannot hold together with the starts of "
                f"{held or 'no state'} in {self.name!r}: index reduction computes them from "
                f"the states {self.state_names}; give consistent start values, or "
                f"`initial=` on the states")
        x = value[:self.nx].copy()
        z = value[self.nx:].copy() if with_z else np.array(z0, dtype=float).copy()
        return x, z

    # -------------------------------------------------------------------- expressions
    def expression(self, name: str) -> ca.SX:
        """The value of any named variable as an expression of (t, x, z, u, table_u, p)."""
        if name in self._observed:
            return self._observed[name]
        if name in self.parameter_names:
            return self.p[self.parameter_names.index(name)]
        raise KeyError(self._unknown(name))

    def closed_form(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """(ode, alg, y) with internal time tables replaced by closed-form functions of t."""
        if not self.tables:
            return self.ode, self.alg, self.y
        forms = ca.vertcat(*[tb.expression(self.t) for tb in self.tables])
        out = ca.substitute([self.ode, self.alg, self.y], [self.table_u], [forms])
        return out[0], out[1], out[2]

    @cached_property
    def dae_function(self) -> ca.Function:
        """``(t, x, z, u, table_u, p) -> (ode, alg)``."""
        return ca.Function("dae", [self.t, self.x, self.z, self.u, self.table_u, self.p],
                           [self.ode, self.alg], ["t", "x", "z", "u", "table_u", "p"],
                           ["ode", "alg"])

    @cached_property
    def observe_function(self) -> ca.Function:
        """``(t, x, z, u, table_u, p) -> values of every observable`` (one column)."""
        values = ca.vertcat(*[self._observed[n] for n in self.observable_names])
        return ca.Function("observe", [self.t, self.x, self.z, self.u, self.table_u, self.p],
                           [values], ["t", "x", "z", "u", "table_u", "p"], ["v"])

    @cached_property
    def monitored(self) -> list[list[str]]:
        """The observables with a declared physical range or a rated range (see
        `hydrocomp.monitors`), grouped by expression and ranges: the names of one group are
        one trajectory."""
        groups: dict[tuple, list[str]] = {}
        for name in self.observable_names:
            info = self._infos[name]
            bounds = (info.min, info.max, info.rated_min, info.rated_max)
            if info.kind == "parameter" or all(math.isinf(b) for b in bounds):
                continue
            expr = self._observed[name]
            key = (expr.element_hash() if expr.is_scalar() else name, *bounds)
            # A hash collision of two different expressions keeps them apart.
            while key in groups and not ca.is_equal(self._observed[groups[key][0]], expr, 2):
                key = (*key, "x")
            groups.setdefault(key, []).append(name)
        return list(groups.values())

    def extremes_function(self, n: int, jit: bool = False) -> ca.Function:
        """``(t [1 x n], X, Z, U, T [rows x n], p [column]) -> (min, max, non-finite)`` of
        each group of `monitored` over the n grid points (the last: how many values are NaN
        or infinite): one mapped call that returns 3 numbers per group, so a check of the
        whole grid converts no trajectory to NumPy. With `jit` the map is compiled to C."""
        cache = self.__dict__.setdefault("_extremes", {})
        if (n, jit) not in cache:
            if len(cache) > 4:
                cache.clear()
            exprs = [self._observed[g[0]] for g in self.monitored]
            f = ca.Function("monitored", [self.t, self.x, self.z, self.u, self.table_u,
                                          self.p], [ca.vertcat(*exprs)])
            t = ca.MX.sym("t", 1, n)
            X, Z = ca.MX.sym("X", self.nx, n), ca.MX.sym("Z", self.nz, n)
            U, T = ca.MX.sym("U", self.nu, n), ca.MX.sym("T", self.table_u.numel(), n)
            p = ca.MX.sym("p", self.n_parameters)
            V = f.map(n)(t, X, Z, U, T, ca.repmat(p, 1, n))
            lo = ca.vertcat(*[ca.mmin(V[k, :]) for k in range(len(exprs))])
            hi = ca.vertcat(*[ca.mmax(V[k, :]) for k in range(len(exprs))])
            # x - x is NaN exactly where x is NaN or infinite.
            bad = ca.sum2((V - V) != 0)
            options = jit_options("-O1") if jit else {}
            cache[n, jit] = ca.Function("extremes", [t, X, Z, U, T, p], [lo, hi, bad],
                                        options)
        return cache[n, jit]

    def __repr__(self) -> str:
        return (f"<Model {self.name!r}: {self.nx} states, {self.nz} algebraic, {self.nu} "
                f"inputs, {len(self.output_names)} outputs, {self.n_parameters} parameters>")


# --------------------------------------------------------------------------- compilation
def _symbolic_pair(residual: ca.SX) -> tuple[ca.SX, ca.SX, float] | None:
    """``a - b`` -> (a, b, +1); ``a + b`` -> (a, b, -1) meaning a = sign * b."""
    if residual.is_op(ca.OP_SUB):
        a, b = residual.dep(0), residual.dep(1)
        if a.is_symbolic() and b.is_symbolic():
            return a, b, 1.0
    if residual.is_op(ca.OP_ADD):
        a, b = residual.dep(0), residual.dep(1)
        if a.is_symbolic() and b.is_symbolic():
            return a, b, -1.0
    return None


def compile(system: Component, *, eliminate_aliases: bool = True,
            max_linear_block: int = 12) -> Model:  # noqa: A001
    """Flatten and analyse `system`; return a `Model` ready to simulate, linearize or export.

    Args:
        eliminate_aliases: substitute ``a = +-b`` and ``a = 0`` before the analysis.
        max_linear_block: algebraic loops that are linear in their unknowns and at most this
            large are solved symbolically; larger or nonlinear loops stay algebraic (DAE).

    Raises:
        StructuralError: when equations and unknowns cannot be matched.
    """
    flat = flatten(system)
    report = CompileReport(n_equations=len(flat.equations))
    name_of = flat.name_of

    by_hash: dict[int, Variable] = {v.sym.element_hash(): v for v in flat.variables}
    input_hashes = {v.sym.element_hash() for v in flat.inputs}
    table_hashes = {v.sym.element_hash() for v, _ in flat.tables}
    known_hashes = input_hashes | table_hashes
    unknown_vars = [v for v in flat.variables if v.sym.element_hash() not in known_hashes]

    der_of: dict[int, ca.SX] = {}
    for v in flat.variables:
        d = derivative_symbol(v.sym)
        if d is not None:
            der_of[v.sym.element_hash()] = d
    all_res = ca.vertcat(*[e.residual for e in flat.equations]) if flat.equations \
        else ca.SX(0, 1)
    used_ders = {}
    if der_of:
        keys = list(der_of)
        dsyms = ca.vertcat(*[der_of[k] for k in keys])
        sp_der = ca.jacobian_sparsity(all_res, dsyms)
        used_cols = set(sp_der.get_triplet()[1])
        used_ders = {keys[c]: der_of[keys[c]] for c in used_cols}
    differential = set(used_ders)
    differentiated = {name_of(by_hash[h].sym) for h in differential if h in by_hash}
    given_starts = {name_of(by_hash[h].sym): float(by_hash[h].start) for h in differential
                    if h in by_hash and by_hash[h].start != 0}

    # ---------------------------------------------------------------- alias elimination
    rep_of: dict[int, tuple[int, float]] = {}  # hash -> (representative hash, sign)
    constant_zero: set[int] = set()
    kept: list[Equation] = []
    if eliminate_aliases:
        parent: dict[int, tuple[int, float]] = {}

        def find(h: int) -> tuple[int, float]:
            sign = 1.0
            while h in parent and parent[h][0] != h:
                nh, s = parent[h]
                sign *= s
                h = nh
            return h, sign

        ZERO = -1

        def priority(h: int) -> tuple:
            if h == ZERO:
                return (0, 0, 0, "")
            var = by_hash[h]
            full = name_of(var.sym)
            rank = 1 if h in known_hashes else (2 if h in differential else 3)
            return (rank, full.count("."), 1 if var.is_flow or "." in var.name else 0, full)

        def union(a: int, b: int, sign: float) -> bool:
            ra, sa = find(a)
            rb, sb = find(b)
            if ra == rb:
                return False
            if (ra == ZERO or ra in known_hashes) and (rb == ZERO or rb in known_hashes):
                return False
            # a = sign*b, a = sa*ra, b = sb*rb  =>  ra = sa*sign*sb*rb
            rel = sa * sign * sb
            if priority(ra) < priority(rb):
                parent[rb] = (ra, rel)  # rb = rel * ra, as rel = +-1
            else:
                parent[ra] = (rb, rel)
            return True

        unknown_hashes = {v.sym.element_hash() for v in unknown_vars}
        for eq in flat.equations:
            r = eq.residual
            if (r.is_symbolic() and r.element_hash() in unknown_hashes
                    and union(r.element_hash(), ZERO, 1.0)):
                continue
            pair = _symbolic_pair(r)
            if pair is not None:
                ha, hb = pair[0].element_hash(), pair[1].element_hash()
                if (ha in by_hash and hb in by_hash and (ha in unknown_hashes
                                                         or hb in unknown_hashes)):
                    # A state equal to an input would need the input's derivative.
                    state_to_input = (ha in differential and hb in known_hashes) or (
                        hb in differential and ha in known_hashes)
                    if not state_to_input and union(ha, hb, pair[2]):
                        continue
            kept.append(eq)

        for h in list(by_hash):
            root, sign = find(h)
            if root != h:
                rep_of[h] = (root, sign)
                if root == ZERO:
                    constant_zero.add(h)
        # A differential variable aliased to a non-differential representative makes the
        # representative differential (its derivative replaces the alias's).
        for h, (root, _) in rep_of.items():
            if h in differential and root != ZERO and root not in differential:
                if root in known_hashes:
                    raise StructuralError(
                        f"variable {name_of(by_hash[h].sym)!r} is differentiated but equal "
                        f"to the input {name_of(by_hash[root].sym)!r}, whose derivative is "
                        f"not known; smooth the input with a filter component"
                    )
                differential.add(root)
                d = derivative_symbol(by_hash[root].sym)
                if d is None:
                    d = der(by_hash[root].sym)
                used_ders[root] = d
    else:
        kept = list(flat.equations)

    report.n_aliases = len(rep_of) - len(constant_zero)
    report.n_constants = len(constant_zero)

    old_syms: list[ca.SX] = []
    new_exprs: list[ca.SX] = []
    for h, (root, sign) in rep_of.items():
        old_syms.append(by_hash[h].sym)
        new_exprs.append(ca.SX(0) if root == -1 else sign * by_hash[root].sym)
        if h in used_ders:
            old_syms.append(used_ders[h])
            new_exprs.append(ca.SX(0) if root == -1 else sign * used_ders[root])

    residuals = ca.vertcat(*[e.residual for e in kept]) if kept else ca.SX(0, 1)
    if old_syms:
        residuals = ca.substitute(residuals, ca.vertcat(*old_syms), ca.vertcat(*new_exprs))
    labels = [e.origin for e in kept]

    states_h = [h for h in by_hash if h in differential and h not in rep_of]
    alg_h = [v.sym.element_hash() for v in unknown_vars
             if v.sym.element_hash() not in rep_of and v.sym.element_hash() not in differential]
    X = [by_hash[h].sym for h in states_h]
    DX = [used_ders[h] for h in states_h]
    Z = [by_hash[h].sym for h in alg_h]
    var_names = [f"der({name_of(s)})" for s in X] + [name_of(s) for s in Z]
    n_eq = residuals.numel()
    n_unknown = len(DX) + len(Z)

    W = ca.vertcat(*(DX + Z)) if DX or Z else ca.SX(0, 1)
    adjacency = structure.incidence(ca.jacobian_sparsity(residuals, W)) if n_eq else []

    def family_adjacency() -> list[list[int]]:
        if not X:
            return adjacency
        sx = structure.incidence(ca.jacobian_sparsity(residuals, ca.vertcat(*X)))
        return [sorted(set(a) | set(b)) for a, b in zip(adjacency, sx)]

    def structural_error(kind: str, fam: list[list[int]], n_eq: int,
                         n_unknown: int) -> StructuralError:
        eqs, vs = structure.unmatched(fam, n_unknown)
        eq_text = [labels[i] for i in eqs]
        v_text = [var_names[j].removeprefix("der(").removesuffix(")") if j < len(DX)
                  else var_names[j] for j in vs]
        lines = [f"{system.label()}: {kind} ({n_eq} equations, {n_unknown} unknowns)."]
        if eq_text:
            lines.append("Equations that no unknown is left to satisfy (too many, or "
                         "redundant):")
            lines += [f"  - {t}" for t in eq_text]
        if v_text:
            lines.append("Unknowns that no equation determines:")
            lines += [f"  - {t}" for t in v_text]
        return StructuralError("\n".join(lines), eq_text, v_text)

    if n_eq != n_unknown:
        raise structural_error("the system is unbalanced", family_adjacency(), n_eq, n_unknown)

    match = structure.maximum_matching(adjacency, n_unknown)
    state_index = list(range(len(X)))
    derivative_of_state = list(range(len(DX)))  # index into W of each state's derivative
    if np.any(match < 0):
        fam = family_adjacency()
        fam_match = structure.maximum_matching(fam, n_unknown)
        if np.any(fam_match < 0):
            raise structural_error("the system is structurally singular", fam, n_eq,
                                   n_unknown)
        residuals, W, labels, var_names, X, derivative_of_state = _reduce_index(
            system, flat, residuals, X, DX, Z, labels, var_names, match, report)
        state_index = list(range(len(X)))
        adjacency = structure.incidence(ca.jacobian_sparsity(residuals, W))
        match = structure.maximum_matching(adjacency, W.numel())
        if np.any(match < 0):
            raise structural_error("the index-reduced system is structurally singular",
                                   adjacency, W.numel(), W.numel())

    # ---------------------------------------------------------------- causalization
    blocks = structure.block_triangular_order(adjacency, match)
    eq_var = {i: int(match[i]) for i in range(len(match))}
    solved_syms: list[ca.SX] = []
    solved_defs: list[ca.SX] = []
    alg_res: list[ca.SX] = []
    alg_vars: list[int] = []
    reference = _ReferencePoint(flat)
    for block in blocks:
        v = ca.vertcat(*[W[eq_var[i]] for i in block])
        r = ca.vertcat(*[residuals[i] for i in block])
        if len(block) <= max_linear_block:
            coeff = ca.jacobian(r, v)
            if not ca.depends_on(coeff, v) and ca.sprank(coeff.sparsity()) == len(block):
                # Linear in its unknowns: r = coeff v + rest, solved symbolically.
                rest = ca.substitute(r, v, ca.SX.zeros(v.shape))
                sol = (-rest / coeff if len(block) == 1
                       else _solve_linear_block(coeff, rest, reference))
                if sol is not None:
                    solved_syms.extend(v[k] for k in range(len(block)))
                    solved_defs.extend(sol[k] for k in range(len(block)))
                    continue
        for i in block:
            alg_res.append(residuals[i])
            alg_vars.append(eq_var[i])
    report.n_explicit = len(solved_syms)
    report.algebraic_blocks = [[var_names[eq_var[i]] for i in b] for b in blocks
                               if len(b) > 1 or eq_var[b[0]] in alg_vars]

    z_syms = [W[j] for j in alg_vars]
    z_names = [var_names[j] for j in alg_vars]

    # Every named quantity, through aliases, as an expression of the remaining symbols.
    observed_syms: list[tuple[str, ca.SX, Variable | None]] = []
    for v in flat.variables:
        h = v.sym.element_hash()
        if h in rep_of:
            root, sign = rep_of[h]
            expr = ca.SX(0) if root == -1 else sign * by_hash[root].sym
        else:
            expr = v.sym
        observed_syms.append((name_of(v.sym), expr, v))
    state_syms = [X[k] for k in state_index]
    ode_exprs = [W[derivative_of_state[k]] for k in range(len(state_index))]
    for k, s in enumerate(state_syms):
        observed_syms.append((f"der({name_of(s)})", ode_exprs[k], None))

    pieces = ca.vertcat(*(ode_exprs + alg_res + [e for _, e, _ in observed_syms]))
    flat_pieces = _resolve(solved_syms, solved_defs, pieces) if solved_syms else pieces
    nx_, nz_ = len(ode_exprs), len(alg_res)
    ode = [flat_pieces[k] for k in range(nx_)]
    alg = [flat_pieces[nx_ + k] for k in range(nz_)]
    obs_exprs = [flat_pieces[nx_ + nz_ + k] for k in range(len(observed_syms))]

    # ---------------------------------------------------------------- names and metadata
    infos: dict[str, VariableInfo] = {}
    observed: dict[str, ca.SX] = {}
    for (nm, _, var), ex in zip(observed_syms, obs_exprs):
        observed.setdefault(nm, ex)
        if var is not None:
            infos[nm] = VariableInfo(nm, "observed", var.unit, var.description, var.start,
                                     var.nominal, var.min, var.max,
                                     rated_min=var.rated_min, rated_max=var.rated_max,
                                     rated_min_text=var.rated_min_text,
                                     rated_max_text=var.rated_max_text,
                                     display_unit=var.display_unit)
        else:
            infos[nm] = VariableInfo(nm, "observed")
    state_names = [name_of(s) for s in state_syms]
    for nm in state_names:
        infos[nm].kind = "state"
    alg_names = []
    for s, nm in zip(z_syms, z_names):
        alg_names.append(nm)
        if nm in infos:
            infos[nm].kind = "algebraic"
        else:
            infos[nm] = VariableInfo(nm, "algebraic", nominal=1.0)
            observed[nm] = s
    aliases = _alias_starts(rep_of, by_hash, name_of, infos, set(state_names),
                            set(alg_names), differentiated)
    input_names = [name_of(v.sym) for v in flat.inputs]
    for nm in input_names:
        infos[nm].kind = "input"
    output_names = [name_of(v.sym) for v in flat.outputs]
    for nm in output_names:
        infos[nm].kind = "output"
    parameter_names = [pv.path for pv in flat.parameters]
    decls = {}
    for pv in flat.parameters:
        d = pv.declaration
        infos[pv.path] = VariableInfo(pv.path, "parameter", d.unit, d.description, pv.value,
                                      1.0, d.min, d.max, d.min_inclusive, d.max_inclusive,
                                      display_unit=d.display_unit)
        decls[pv.path] = d
    model = Model(
        system.name or type(system).__name__,
        x=state_syms, z=z_syms, u=[v.sym for v in flat.inputs],
        p=[pv.sym for pv in flat.parameters], ode=ode, alg=alg, observed=observed,
        infos=infos, state_names=state_names, algebraic_names=alg_names,
        input_names=input_names, output_names=output_names, parameter_names=parameter_names,
        tables=[(v.sym, tb) for v, tb in flat.tables], parameter_decls=decls, report=report,
        aliases=aliases,
    )
    _dummy_starts(model, given_starts)
    return model


def _dummy_starts(model: Model, given: dict[str, float]) -> None:
    """Keep the start values given on variables that index reduction did not keep as
    states (an inertia behind a gear of ratio -1 whose other side became the state): the
    states are moved, by least squares from their own starts with the states that have a
    given start held, until every such variable has its start (`Model.start_constraints`);
    starts that cannot all hold raise `StructuralError` naming them. Without this the
    start of the eliminated side was dropped silently."""
    pending = {n: v for n, v in given.items()
               if n not in model.state_names
               and not (n in model.aliases and model.aliases[n][0] in model.state_names)}
    if not pending:
        return
    model.start_constraints = pending
    model.start_held = [n for n in model.state_names if n in given]
    model.x0, model.z0 = model.consistent_starts(model.x0, model.z0, model.p0)
    for k, n in enumerate(model.state_names):
        model._infos[n].start = float(model.x0[k])


def _alias_starts(rep_of: dict[int, tuple[int, float]], by_hash: dict, name_of: Any,
                  infos: dict[str, VariableInfo], states: set[str], algebraic: set[str],
                  differentiated: set[str]) -> dict[str, tuple[str, float]]:
    """The variables eliminated as ``a = sign * b`` of a state or algebraic variable b, by
    name: ``{a: (b, sign)}``; and each state's start value taken from its aliases.

    A start value counts as given when its variable is differentiated in its own component
    (a state there: an inertia's ``w_start``, a mass's ``s_start``) and is not 0; port
    potentials and other guesses do not count. A state keeps its own given start, or else
    takes its aliases' (a rigidly coupled second inertia's, a mass's behind a damper's
    relative position), which alias elimination would otherwise lose silently; two
    different given starts of one state contradict each other and raise `StructuralError`
    naming both."""
    members: dict[str, list[tuple[str, float, float]]] = {}
    aliases: dict[str, tuple[str, float]] = {}
    for h, (root, sign) in rep_of.items():
        if root == -1:
            continue
        rep = name_of(by_hash[root].sym)
        if rep in states or rep in algebraic:
            alias = name_of(by_hash[h].sym)
            aliases[alias] = (rep, sign)
            members.setdefault(rep, []).append((alias, sign, float(by_hash[h].start)))
    for rep, group in members.items():
        if rep not in states:
            continue
        given = ([(rep, infos[rep].start)]
                 if rep in differentiated and infos[rep].start != 0 else [])
        given += [(alias, sign * start) for alias, sign, start in group
                  if alias in differentiated and start != 0]
        if len({value for _, value in given}) > 1:
            text = ", ".join(f"{n} = {v!r}" for n, v in given)
            raise StructuralError(
                f"the start values {text} (signed as {rep!r}) contradict each other: the "
                f"connections make them one state, {rep!r}; give the start on one of them")
        if given:
            infos[rep].start = given[0][1]
    return aliases


class _ReferencePoint:
    """Points at which to evaluate symbolic coefficients numerically.

    The first is the parameter values and for every variable its start value or, when that
    is zero, a reproducible fraction of its nominal value (so that the right-hand sides of
    linear blocks are not all zero). The others scatter every variable over a factor of 4
    either side of that value, with either sign where its range allows, so that a choice
    made at one point is tested where the circuit will run.
    """

    def __init__(self, flat, n_points: int = 6) -> None:
        rng = np.random.default_rng(20260101)
        self.n_points = n_points
        self.values: dict[int, np.ndarray] = {}
        for v in flat.variables:
            base = v.start if v.start != 0 else v.nominal * rng.uniform(0.3, 0.9)
            self.values[v.sym.element_hash()] = self._scatter(base, v.min < 0, rng)
        for pv in flat.parameters:
            self.values[pv.sym.element_hash()] = np.full(n_points, float(pv.value))
        self._rng = rng

    def _scatter(self, base: float, signed: bool, rng: np.random.Generator) -> np.ndarray:
        values = base * np.exp2(rng.uniform(-2.0, 2.0, self.n_points))
        if signed:
            values *= rng.choice([-1.0, 1.0], self.n_points)
        values[0] = base
        return values

    def value(self, sym: ca.SX) -> np.ndarray:
        h = sym.element_hash()
        if h not in self.values:  # derivatives, time
            self.values[h] = self._scatter(self._rng.uniform(0.3, 0.9), True, self._rng)
        return self.values[h]

    def evaluate(self, exprs: list[ca.SX]) -> list[list[np.ndarray]] | None:
        """The expressions at every point (outer list: points), or None when an external
        call refuses a point."""
        syms = ca.symvar(ca.vertcat(*[ca.vec(e) for e in exprs]))
        f = ca.Function("reference", syms, exprs)
        columns = [self.value(s) for s in syms]
        out = []
        for k in range(self.n_points):
            try:
                out.append([np.array(o, dtype=float) for o in f.call([c[k] for c in columns])])
            except RuntimeError:
                return None
        return out


def _power_of_two(x: np.ndarray) -> np.ndarray:
    return np.exp2(np.round(np.log2(x)))


def _equilibrate(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column scalings in powers of two (exact) that bring every row and column
    maximum of |A| near 1 (Ruiz's iteration)."""
    n, m = A.shape
    row, col = np.ones(n), np.ones(m)
    A = np.abs(A)
    for _ in range(30):
        scaled = A * row[:, None] * col[None, :]
        r_max = scaled.max(axis=1)
        c_max = scaled.max(axis=0)
        r_max[r_max == 0] = 1.0
        c_max[c_max == 0] = 1.0
        if np.all(np.abs(np.log2(r_max)) < 1) and np.all(np.abs(np.log2(c_max)) < 1):
            break
        row /= _power_of_two(np.sqrt(r_max))
        col /= _power_of_two(np.sqrt(c_max))
    return row, col


#: A pivot is accepted only if, at every reference point, it is at least this fraction of
#: the largest entry left in the equilibrated matrix; smaller ones could vanish elsewhere.
PIVOT_THRESHOLD = 1e-3


def _solve_linear_block(coeff: ca.SX, rest: ca.SX, reference: _ReferencePoint
                        ) -> ca.SX | None:
    """Symbolic solution of ``coeff v + rest = 0``, or None when it cannot be trusted.

    Gaussian elimination with complete pivoting, the pivots chosen numerically on the
    equilibrated matrix (rows and columns scaled in powers of two) at several reference
    points and then fixed in the symbolic expression. CasADi's own symbolic `solve` uses a
    QR factorization without pivoting: on the blocks of hydraulic nodes (``der(p) = K/V q``,
    coefficients 1e13 beside flow balances with coefficients 1) its solution kept about
    five digits, so that flows cancelling at a node left a pressure derivative of 1e3 Pa/s
    where the exact one is 0. Elimination with unit-coefficient pivots first reproduces
    such cancellations exactly. The result is checked at every reference point against a
    pivoted numeric solve; a pivot that is small at any point, or a mismatch, keeps the
    block as algebraic equations for the integrator's Newton solver.
    """
    n = coeff.size1()
    evaluated = reference.evaluate([coeff, rest])
    if evaluated is None or not all(np.all(np.isfinite(A)) and np.all(np.isfinite(b))
                                    for A, b in evaluated):
        return None
    row, col = _equilibrate(evaluated[0][0])
    S = np.array([A * row[:, None] * col[None, :] for A, _ in evaluated])
    constant = np.array([[coeff[i, j].is_constant() for j in range(n)] for i in range(n)])
    M = [[coeff[i, j] for j in range(n)] for i in range(n)]
    b = [rest[i] for i in range(n)]
    rows, cols = list(range(n)), list(range(n))
    order: list[tuple[int, int]] = []
    for _ in range(n):
        sub = np.abs(S[:, rows][:, :, cols])
        peak = sub.max(axis=(1, 2))
        if np.any(peak == 0):
            return None
        score = (sub / peak[:, None, None]).min(axis=0)
        # Among near-best pivots take a constant one: its value is the same everywhere.
        near = score >= 0.5 * score.max()
        pick = np.where(near & constant[np.ix_(rows, cols)], score + 1.0, score)
        a, c = np.unravel_index(int(np.argmax(pick)), pick.shape)
        if score[a, c] < PIVOT_THRESHOLD:
            return None
        i, j = rows.pop(a), cols.pop(c)
        order.append((i, j))
        pivot = M[i][j]
        for r in rows:
            if M[r][j].is_zero():
                continue
            factor = M[r][j] / pivot
            for k in cols:
                if not M[i][k].is_zero():
                    M[r][k] = M[r][k] - factor * M[i][k]
                    constant[r, k] = M[r][k].is_constant()
            b[r] = b[r] - factor * b[i]
            M[r][j] = ca.SX(0)
            S[:, r, :] -= (S[:, r, j] / S[:, i, j])[:, None] * S[:, i, :]
    v: list[ca.SX] = [ca.SX(0)] * n
    for i, j in reversed(order):
        acc = b[i]
        for k in range(n):
            if k != j and not M[i][k].is_zero():
                acc = acc + M[i][k] * v[k]
        v[j] = -acc / M[i][j]
    sol = ca.vertcat(*v)
    got = reference.evaluate([sol])
    if got is None:
        return None
    for (A, bb), (x,) in zip(evaluated, got):
        Ae = A * row[:, None] * col[None, :]
        with np.errstate(all="ignore"):
            expected = col * np.linalg.solve(Ae, -row * bb.ravel())
        # Compared in the equilibrated unknowns, where the components are of one magnitude
        # (a derivative that is zero by cancellation of flows is then judged against them).
        error = np.abs(x.ravel() - expected) / col
        if not error.max() <= 1e-8 * (np.abs(expected / col).max() + 1e-300):
            return None
    return sol


def _contains_call(expr: ca.SX) -> bool:
    """Whether an SX expression calls an external Function (an interpolant, say)."""
    f = ca.Function("scan", [ca.vertcat(*ca.symvar(expr))], [expr])
    return any(f.instruction_id(k) == ca.OP_CALL for k in range(f.n_instructions()))


def _resolve(syms: list[ca.SX], defs: list[ca.SX], pieces: ca.SX) -> ca.SX:
    """Substitute the triangular definitions ``syms[k] = defs[k](syms[:k], ...)`` into
    `pieces`.

    `substitute_inplace` does this in one pass, but it drops function-call nodes (casadi
    3.8.2), so expressions with calls are resolved level by level with `substitute`, one pass
    per level of the dependency chain.
    """
    v, d = ca.vertcat(*syms), ca.vertcat(*defs)
    if not (_contains_call(d) or _contains_call(pieces)):
        _, out = ca.substitute_inplace([v], [d], [pieces], False)
        return out[0]
    solved = {sym.element_hash() for sym in syms}

    def mentions(expr: ca.SX) -> list[str]:
        # symvar is structural; depends_on follows sparsity and misses a call's arguments.
        return [str(sym) for sym in ca.symvar(expr) if sym.element_hash() in solved]

    start_size = max(ca.n_nodes(d), 1)
    for _ in range(len(syms) + 1):
        if not mentions(d):
            return ca.substitute(pieces, v, d)
        d = ca.substitute(d, v, d)
        if ca.n_nodes(d) > 1000 * start_size:
            break
    # A function call's arguments contain a variable solved after the call's output: the
    # callee's sparsity hid a dependence that substitution cannot resolve.
    stuck = mentions(d)
    raise StructuralError(
        "the explicitly solved equations form a cycle through a function call (an imported "
        "FMU or a table whose arguments depend on its own result); variables involved: "
        + ", ".join(stuck[:10]) + ("..." if len(stuck) > 10 else "")
        + ". Call the function with only the arguments each output depends on.")


def _reduce_index(system, flat, residuals, X, DX, Z, labels, var_names, match, report):
    """Pantelides and dummy derivatives.

    Returns (residuals, unknowns W, equation labels, unknown names, states, and for each
    state the index in W of its derivative) of the augmented, index-1 system.
    """
    nx = len(X)
    name_of = flat.name_of
    # Variables: X (0..nx-1), DX (nx..2nx-1), Z; derivative links X -> DX.
    syms: list[ca.SX] = list(X) + list(DX) + list(Z)
    names: list[str] = [name_of(s) for s in X] + list(var_names)
    links = [nx + k for k in range(nx)] + [-1] * (nx + len(Z))
    adjacency = structure.incidence(ca.jacobian_sparsity(residuals, ca.vertcat(*syms)))
    initial = [-1] * len(syms)
    for i, j in enumerate(match):
        if j >= 0:
            initial[nx + j] = i
    result = structure.pantelides(adjacency, links, initial_assign=initial)

    # New derivative variables are appended after their base variable.
    a_inv = result.var_antiderivative()
    for k in range(len(syms), result.n_vars):
        names.append(f"der({names[a_inv[k]]})")
        syms.append(ca.SX.sym(names[k]))
    known = [v.sym for v in flat.inputs] + [v.sym for v, _ in flat.tables]
    res_all = [residuals[i] for i in range(residuals.numel())]
    labels_all = list(labels)
    b_inv = result.eq_antiderivative()
    for i in range(residuals.numel(), result.n_eqs):
        base = b_inv[i]
        r = res_all[base]
        if known and ca.depends_on(r, ca.vertcat(*known)):
            raise StructuralError(
                f"{system.label()}: index reduction needs the time derivative of "
                f"'{labels_all[base]}', which contains an input; give the input as a smooth "
                f"signal inside the model or add compliance")
        inside = [k for k in result.adjacency[base] if result.var_derivative[k] >= 0]
        v = ca.vertcat(*[syms[k] for k in inside])
        dv = ca.vertcat(*[syms[result.var_derivative[k]] for k in inside])
        res_all.append(ca.jtimes(r, v, dv) + ca.jacobian(r, time))
        labels_all.append(f"d/dt [{labels_all[base]}]")
        report.differentiated_equations.append(labels_all[base])

    # Jacobians for the dummy selection, at start values and parameter values.
    start_by_name = {flat.name_of(v.sym): v.start for v in flat.variables}
    start = [start_by_name.get(n, 0.0) for n in names]
    p_syms = ca.vertcat(*[pv.sym for pv in flat.parameters]) if flat.parameters \
        else ca.SX(0, 1)
    p_vals = [pv.value for pv in flat.parameters]
    free = ca.vertcat(*known) if known else ca.SX(0, 1)

    def jacobian(eqs: list[int], cols: list[int]) -> np.ndarray:
        jac = ca.jacobian(ca.vertcat(*[res_all[e] for e in eqs]),
                          ca.vertcat(*[syms[c] for c in cols]))
        f = ca.Function("dummy_jacobian", [ca.vertcat(*syms), p_syms, free, time], [jac])
        return np.array(f(start, p_vals, np.zeros(free.numel()), 0.0))

    dummies = structure.select_dummy_derivatives(result, jacobian)
    report.dummy_derivatives = sorted(names[d] for d in dummies)

    states = [j for j in range(result.n_vars)
              if result.var_derivative[j] >= 0 and result.var_derivative[j] not in dummies]
    state_set = set(states)
    unknowns = [j for j in range(result.n_vars) if j not in state_set]
    position = {j: k for k, j in enumerate(unknowns)}
    for j in range(result.n_vars):
        flat.names.setdefault(syms[j].element_hash(), names[j])
    return (ca.vertcat(*res_all), ca.vertcat(*[syms[j] for j in unknowns]), labels_all,
            [names[j] for j in unknowns], [syms[j] for j in states],
            [position[result.var_derivative[j]] for j in states])


register_compiler(compile)
