"""Weights, generalized plants, H-infinity synthesis and controller order reduction (thesis
sections 4.3-4.4, eqs 4.5-4.10, Tables 5-7).

Signals and units (velocity control; position control reads rad for rad/s):

- ``u`` [deg]: pump swash angle commanded by the controller (w_u = 1/12 per degree: the
  control weight allows 12 degrees of the pump's 17).
- ``y`` [rad/s]: motor speed; ``w`` [rad/s]: a disturbance at the plant output (or a
  reference: the error is the same up to its sign); ``v = -y`` the controller's input.
- ``u_delta``/``y_delta``: the input and output of the normalized uncertainty block.

Generalized plants, inputs ``[u_delta, w, u]`` and outputs ``[y_delta, z1, z2, v]``::

    multiplicative (eq 4.9):  y = G (u + u_delta) + w,   y_delta = w_I u
    additive (eq 4.10):       y = G u + u_delta + w,     y_delta = w_A u
    both:                     z1 = w_P y,  z2 = w_u u,  v = -y

so that the lower LFT with the controller, ``u = K v``, gives N of eq 4.12 with
``N22 = [w_P S; -w_u K S]``, ``N11 = -w_I T`` (multiplicative) or ``-w_A K S`` (additive).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.linalg import matrix_balance

from . import require_control

if TYPE_CHECKING:
    import control

UNCERTAINTY_KINDS = ("multiplicative", "additive")

#: Largest pump swash command the control weight allows [deg] (thesis: w_u = 1/12).
MAX_SWASH_COMMAND_DEG = 12.0

#: Pole shift of the position plant's integrator during synthesis [rad/s] (thesis 4.4).
INTEGRATOR_SHIFT = 1e-3

#: Controller poles faster than this are removed by DC-matched reduction [rad/s]
#: (about 160 Hz: fifty times the design bandwidth of 3 Hz, thirty times the hydraulic
#: mode of the swing drive; the thesis removed poles at 1160 Hz and 3883 Hz).
REDUCTION_CUTOFF = 1e3


@dataclass(frozen=True)
class PerformanceSpec:
    """Performance weight ``w_P(s) = (s/M + w_B) / (s + w_B A)`` (eq 4.5).

    Attributes:
        bandwidth_hz: w_B [Hz] as in Table 5; the weight uses ``2 pi w_B`` rad/s.
        high_frequency_error: M [1], the largest |S| allowed at high frequency.
        low_frequency_error: A [1], the largest |S| allowed at low frequency.
    """

    bandwidth_hz: float
    high_frequency_error: float
    low_frequency_error: float

    @property
    def bandwidth(self) -> float:
        """w_B [rad/s]."""
        return 2.0 * math.pi * self.bandwidth_hz

    def weight(self) -> control.TransferFunction:
        ct = require_control()
        wb, M, A = self.bandwidth, self.high_frequency_error, self.low_frequency_error
        return ct.tf([1.0 / M, wb], [1.0, wb * A])

    def as_dict(self) -> dict[str, float]:
        return {"bandwidth_Hz": self.bandwidth_hz, "bandwidth_rad_s": self.bandwidth,
                "M": self.high_frequency_error, "A": self.low_frequency_error}


#: Table 5: the weight used for design, and the more relaxed one used for analysis.
DESIGN_SPEC = PerformanceSpec(bandwidth_hz=3.0, high_frequency_error=2.0,
                              low_frequency_error=0.01)
ANALYSIS_SPEC = PerformanceSpec(bandwidth_hz=1.0, high_frequency_error=3.0,
                                low_frequency_error=0.1)


def control_weight(max_command_deg: float = MAX_SWASH_COMMAND_DEG) -> float:
    """w_u [1/deg]: the control signal is the pump swash angle in degrees."""
    return 1.0 / max_command_deg


def generalized_plant(plant: Any, uncertainty_weight: Any, performance_weight: Any,
                      uncertainty: str = "multiplicative",
                      control_weight: float | None = MAX_SWASH_COMMAND_DEG ** -1
                      ) -> control.StateSpace:
    """The generalized plant P of eq 4.9 (multiplicative) or eq 4.10 (additive), built with
    `control.interconnect` from named blocks (see the module docstring).

    Args:
        plant: nominal plant G (deg -> rad/s or rad).
        uncertainty_weight: w_I or w_A.
        performance_weight: w_P.
        uncertainty: "multiplicative" or "additive".
        control_weight: w_u [1/deg]; None leaves out the output z2.

    Returns:
        A StateSpace with inputs ``u_delta, w, u`` and outputs ``y_delta, z1, [z2,] v``.
    """
    ct = require_control()
    if uncertainty not in UNCERTAINTY_KINDS:
        raise ValueError(f"uncertainty must be one of {UNCERTAINTY_KINDS}, got {uncertainty!r}")
    blocks = [
        ct.ss(plant, inputs="u_plant", outputs="y_plant", name="G"),
        ct.ss(performance_weight, inputs="y", outputs="z1", name="w_P"),
        ct.ss(uncertainty_weight, inputs="u", outputs="y_delta", name="w_unc"),
        ct.ss([], [], [], [[-1.0]], inputs="y", outputs="v", name="measurement"),
    ]
    outputs = ["y_delta", "z1", "v"]
    if control_weight is not None:
        blocks.append(ct.ss([], [], [], [[control_weight]], inputs="u", outputs="z2",
                            name="w_u"))
        outputs = ["y_delta", "z1", "z2", "v"]
    if uncertainty == "multiplicative":
        blocks += [ct.summing_junction(["u", "u_delta"], "u_plant", name="input_sum"),
                   ct.summing_junction(["y_plant", "w"], "y", name="output_sum")]
    else:
        blocks += [ct.summing_junction(["u"], "u_plant", name="input_sum"),
                   ct.summing_junction(["y_plant", "u_delta", "w"], "y", name="output_sum")]
    P = ct.interconnect(blocks, inplist=["u_delta", "w", "u"], outlist=outputs,
                        name=f"P_{uncertainty}")
    return ct.ss(P.A, P.B, P.C, P.D, inputs=["u_delta", "w", "u"], outputs=outputs)


def balanced(sys: Any) -> control.StateSpace:
    """The same system after a diagonal similarity that balances the rows and columns of A
    (powers of two, exact): the fitted weights can have corner frequencies decades apart,
    and the H-infinity routine's gamma iteration is sensitive to the scaling."""
    ct = require_control()
    if sys.nstates == 0:
        return sys
    A, T = matrix_balance(np.asarray(sys.A), permute=False)
    Tinv = np.diag(1.0 / np.diag(T))
    return ct.ss(A, Tinv @ sys.B, sys.C @ T, sys.D, inputs=sys.input_labels,
                 outputs=sys.output_labels)


@dataclass
class Synthesis:
    """An H-infinity controller and its generalized plant.

    Attributes:
        controller: K (output unit -> deg), from v = -y to u, in real modal coordinates.
        gamma: the gamma estimate of the synthesis (slycot's SB10AD through
            `control.hinfsyn`).
        achieved_norm: H-infinity norm of lft(P, K) computed afterwards
            (`control.norm`). SB10AD lowers gamma until the closed loop loses stability,
            so its estimate can lie below what the returned controller reaches; this is
            the value to quote.
        plant: the generalized plant used (design performance weight).
        rcond: reciprocal condition estimates of SB10AD (control and measurement
            transformations, X and Y Riccati equations).
    """

    controller: Any
    gamma: float
    achieved_norm: float
    plant: Any
    rcond: np.ndarray


def modal_coordinates(sys: Any) -> control.StateSpace:
    """The same controller in real block-diagonal modal coordinates
    (`control.modal_form`). An H-infinity-optimal controller often has a pole decades
    faster than the others; in modal coordinates it no longer spoils the conditioning of
    frequency responses and closed-loop matrices."""
    ct = require_control()
    modal, _ = ct.modal_form(sys)
    return ct.ss(modal.A, modal.B, modal.C, modal.D, inputs=sys.input_labels,
                 outputs=sys.output_labels)


def hinf_synthesis(P: Any) -> Synthesis:
    """`control.hinfsyn` on a generalized plant with one measurement and one control input
    (its last input and output), after balancing its state matrix."""
    ct = require_control()
    Pb = balanced(P)
    K, _, gamma, rcond = ct.hinfsyn(Pb, 1, 1)
    K = modal_coordinates(ct.ss(K.A, K.B, K.C, K.D, inputs="v", outputs="u"))
    achieved = float(ct.norm(Pb.lft(K), "inf"))
    return Synthesis(K, float(gamma), achieved, P, np.asarray(rcond, dtype=float))


@dataclass
class Reduction:
    """A controller with its fast poles removed by DC-matched truncation (Table 7).

    Attributes:
        controller: the reduced controller.
        original: the full controller.
        removed_poles: poles removed [rad/s, complex].
        cutoff: the speed above which poles were removed [rad/s].
    """

    controller: Any
    original: Any
    removed_poles: np.ndarray
    cutoff: float
    kept_poles: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def orders(self) -> tuple[int, int]:
        return int(self.original.nstates), int(self.controller.nstates)


def _modal_blocks(A: np.ndarray, rtol: float = 1e-6) -> list[list[int]]:
    """State indices of the 1x1 and 2x2 diagonal blocks of a (numerically) block-diagonal
    real modal matrix: two states form a complex-pair block when their coupling is not
    negligible against their diagonal entries (the transformation leaves round-off
    couplings of about 1e-15 relative)."""
    blocks, i, n = [], 0, A.shape[0]
    while i < n:
        if i + 1 < n:
            scale = max(abs(A[i, i]), abs(A[i + 1, i + 1]), 1e-300)
            coupled = min(abs(A[i + 1, i]), abs(A[i, i + 1])) > rtol * scale
        else:
            coupled = False
        blocks.append([i, i + 1] if coupled else [i])
        i += 2 if coupled else 1
    return blocks


def reduce_controller(controller: Any, cutoff: float = REDUCTION_CUTOFF) -> Reduction:
    """Remove the controller poles faster than `cutoff` [rad/s] keeping the DC gain:
    `control.modal_form` puts the controller in block-diagonal modal coordinates, and
    `control.modred(method="matchdc")` eliminates the fast modes (their states are set to
    their equilibrium, so the reduced controller has the same DC gain; the thesis's
    "DC-gain-matched" removal of its 3883 Hz and 1160 Hz poles)."""
    ct = require_control()
    modal, _ = ct.modal_form(controller)
    A = np.asarray(modal.A)
    fast, removed, kept = [], [], []
    for block in _modal_blocks(A):
        eig = np.linalg.eigvals(A[np.ix_(block, block)])
        if np.all(np.abs(eig) > cutoff):
            fast += block
            removed += list(eig)
        else:
            kept += list(eig)
    reduced = ct.modred(modal, fast, method="matchdc", warn_unstable=False) if fast else modal
    reduced = ct.ss(reduced.A, reduced.B, reduced.C, reduced.D, inputs="v", outputs="u")
    return Reduction(reduced, controller, np.array(removed), cutoff, np.array(kept))


def controller_summary(controller: Any) -> dict[str, Any]:
    """Order, poles, zeros and DC gain of a controller, JSON-ready."""
    ct = require_control()
    poles = np.sort_complex(np.asarray(controller.poles()))
    zeros = np.sort_complex(np.asarray(ct.zeros(controller)))
    return {"order": int(controller.nstates),
            "poles_rad_s": [[float(p.real), float(p.imag)] for p in poles],
            "zeros_rad_s": [[float(z.real), float(z.imag)] for z in zeros],
            "dc_gain_deg_per_unit": float(np.real(ct.dcgain(controller))),
            "fastest_pole_Hz": float(np.max(np.abs(poles)) / (2 * math.pi))
            if poles.size else 0.0}
