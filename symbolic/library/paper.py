"""The paper's own choices for its cart-pole, as one object used only when asked for.

Table 2: :math:`z_1 = 1/\\cos e_1 \\in [1, 1/\\cos 0.2]`, :math:`z_2 = \\sin e_1/e_1 \\in [\\sin 0.2/0.2, 1]`,
and (15):

.. math::

    A(z) = \\begin{bmatrix} 0&0&1&0\\\\0&0&0&1\\\\0&0&0&0\\\\ g z_1 z_2 & 0 & -\\frac{d}{m_p l} z_1 & 0\\end{bmatrix},
    \\qquad B(z) = \\begin{bmatrix}0\\\\0\\\\1\\\\ -\\frac{I + m_p l^2}{m_p l} z_1\\end{bmatrix}.

Section 4 also fixes :math:`\\mu = 21.6009` (derived in the wrong direction, see the README), the decay
rate :math:`\\alpha = 1`, the output :math:`|e_2| \\le 0.4`, :math:`\\bar e(0) = [-0.1, 0.1, 0, 0]`, the
voltage interface :math:`v = -\\tau/9.6`, the disturbance pulse and the printed P and F_j.  They live in
:data:`PAPER`; nothing else in lmict refers to them.  The DC motor printed in Section 4 is :class:`MotorModel`,
the model the simulation's ``motor`` actuator takes (``--actuator motor``), with its static gains
(:func:`motor_static_gain`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SimulationError
from ..evaluate.simulation import VOLTAGE_GAIN, Pulse, Scenario
from ..problem.definition import DesignProblem, Split
from ..problem.spec import DesignSpec, OutputSpec
from ..sector.polytope import Polytope


@dataclass(frozen=True)
class PaperCase:
    """Everything Section 4 of the paper fixes for its cart-pole (printed values, transcribed)."""

    mu: float = 21.6009
    alpha: float = 1.0
    tau_max: float = 20.0
    output_bound: float = 0.4
    x0: tuple[float, ...] = (-0.1, 0.1, 0.0, 0.0)
    voltage_gain: float = 9.6
    pulse: Pulse = Pulse(5.0 / 6.0, 8.0, 8.3)
    t_final: float = 15.0
    P: tuple[tuple[float, ...], ...] = (
        (124.3233, 79.6337, 28.5935, 42.0703), (79.6337, 61.7024, 18.1400, 27.9064),
        (28.5935, 18.1400, 6.6088, 9.6500), (42.0703, 27.9064, 9.6500, 14.4803))
    F: tuple[tuple[float, ...], ...] = (
        (-126.1094, -52.7746, -31.8751, -36.7767), (-125.5813, -52.2159, -31.7360, -36.5388),
        (-128.9144, -54.0761, -32.4622, -37.5994), (-128.7243, -53.6262, -32.3999, -37.4642))

    @property
    def split(self) -> Split:
        """(14): the cart row actuated, the pole angle commanded (non-collocated)."""
        return Split(commanded=("theta",), actuated=("x",))

    @property
    def box(self) -> dict[str, tuple[float, float]]:
        """Table 2's |e1| <= 0.2 and the velocity box |de1|, |de2| <= 10 of (9); the rail |e2| <= 0.4."""
        return {"e_theta": (-0.2, 0.2), "e_x": (-0.4, 0.4), "de_theta": (-10.0, 10.0), "de_x": (-10.0, 10.0)}

    def output(self) -> OutputSpec:
        """The rail constraint :math:`|e_2| \\le 0.4` with :math:`C_i = [0\\ 1\\ 0\\ 0]`.

        Returns
        -------
        OutputSpec
            One row, bound 0.4 m.
        """
        return OutputSpec(((0.0, 1.0, 0.0, 0.0),), self.output_bound)

    def spec(self, mode: str = "paper") -> DesignSpec:
        """Paper mode: the printed mu, no ellipsoid-in-box; certified mode: mu derived from tau_max.

        Parameters
        ----------
        mode : {"paper", "certified"}
            Paper mode designs with the printed mu = 21.6009 and no ellipsoid-in-box rows; certified mode derives mu.

        Returns
        -------
        DesignSpec
            alpha = 1, tau_max = 20 N, x0, the rail output and the mode's mu and scaling.
        """
        return DesignSpec(mode=mode, alpha=self.alpha, tau_max=(self.tau_max,),
                          mu=self.mu if mode == "paper" else None, x0=self.x0, outputs=(self.output(),),
                          scale=mode != "paper")

    def problem(self, plant, mode: str = "paper") -> DesignProblem:
        """The paper's design problem for ``plant`` (the library cart-pole): Table 2 in paper mode.

        Parameters
        ----------
        plant : Plant
            The library cart-pole (the paper factorization (15) applies to its split).
        mode : {"paper", "certified"}
            Paper mode uses Table 2's factorization, certified mode the automatic one.

        Returns
        -------
        DesignProblem
            The split (14), the box of Table 2 and the spec of ``mode``.
        """
        return DesignProblem(plant, self.split, self.box, self.spec(mode),
                             factorization="paper" if mode == "paper" else "auto")

    def scenario(self) -> Scenario:
        """Section 4's run: x0, 15 s, v = -tau/9.6 with saturation, the pulse at 8 s.

        Returns
        -------
        Scenario
            The paper's run: its x0, 15 s, the voltage interface with saturation and the 5/6 V pulse from 8 to 8.3 s.
        """
        return Scenario(e0=self.x0, t_final=self.t_final, actuator="voltage", disturbance=self.pulse,
                        saturate=True, label="the paper's scenario (Section 4)")

    @property
    def figure_captions(self) -> dict[str, tuple[str, str]]:
        """Figs 2-6 of Section 4: figure key (a state of q = (theta, x), or the input) -> (file stem, wording).

        For :func:`lmict.symbolic.evaluate.figures.build_figures` when it draws the paper's own run."""
        return {"theta": ("fig2_pole_angle", "Fig. 2: pole angle"),
                "x": ("fig3_cart_position", "Fig. 3: cart position"),
                "dtheta": ("fig4_pole_angular_velocity", "Fig. 4: pole angular velocity"),
                "dx": ("fig5_cart_speed", "Fig. 5: cart speed"), "input_voltage": ("fig6_voltage", "Fig. 6: voltage"),
                "input_torque": ("fig6_torque", "Fig. 6: torque")}

    def check_printed_design(self, poly: Polytope, spec: DesignSpec) -> str:
        """Re-check the printed P and F_j against lmict's paper-mode LMIs and the box (a readable report).

        Parameters
        ----------
        poly : Polytope
            The paper-mode polytope of the cart-pole (Table 2's factorization).
        spec : DesignSpec
            The paper-mode spec (:meth:`spec`).

        Returns
        -------
        str
            The report: whether the printed P and F_j satisfy the LMIs (12)-(13), how far the ellipsoid reaches per
            coordinate against the box, x0'Px0, and the largest |tau| the printed mu allows over the box.
        """
        from ..design.certificate import tau_bound_for, verify

        P = np.array(self.P)
        X = np.linalg.inv(P)
        F = [np.array([f]) for f in self.F]
        checks = verify(poly, spec, X, F, (self.mu,), [])
        ok = all(c.ok for c in checks)
        worst = min(checks, key=lambda c: c.min_eig)
        lines = [f"The paper's printed P and F_1..F_4 against its own LMIs (12)-(13): "
                 f"{'all hold' if ok else 'SOME FAIL'} ({len(checks)} LMIs, smallest eigenvalue {worst.min_eig:.3e} "
                 f"in {worst.group})."]
        names = poly.sector.box.names
        for k, b in poly.sector.box.half_widths():
            reach = float(np.sqrt(X[k, k]))
            flag = "  <-- outside the box" if reach > b else ""
            lines.append(f"  ellipsoid e'Pe <= 1 reaches |{names[k]}| = {reach:.4g} (box half-width {b:g}){flag}")
        x0 = np.array(self.x0)
        lines.append(f"  x0' P x0 = {x0 @ P @ x0:.4f}")
        tb = float(max(tau_bound_for(poly, (self.mu,))))
        lines.append(f"  |u| <= mu = {self.mu} allows |tau| up to {tb:.4g} N over the box (limit {self.tau_max:g} N)")
        return "\n".join(lines)


#: the paper's case (Section 4, Tables 1-2, eq. (15))
PAPER = PaperCase()


# ----------------------------------------------------------------------------- the paper's DC motor
@dataclass(frozen=True)
class MotorModel:
    """The DC motor printed in Section 4 of the paper.

    .. math::

        \\dot x_1 = -\\frac{d_m}{J}x_1 + \\frac{K_t}{J}x_2,\\qquad
        \\dot x_2 = -\\frac{K_b}{L_m}x_1 - \\frac{R}{L_m}x_2 - \\frac{k_v}{L_m}v,\\qquad
        \\tau = 600K_t\\,x_2,

    with :math:`x_1` the motor speed, :math:`x_2` the armature current and :math:`k_v = 9.6` the
    input gain.  Assumption on the coupling (the paper gives no gear ratio or pulley radius):

    ``coupling="free"`` (default)
        the printed ODE as it stands: :math:`x_1` is its own state, the rotor is unloaded (no
        reaction of the cart force on the rotor, no link of :math:`x_1` to the cart speed).
    ``coupling="cart"``
        the rotor is rigidly geared to the cart, :math:`x_1 = k_s\\dot q_a` (``speed_ratio`` =
        :math:`k_s` in rad/m); only :math:`x_2` is a state and the back-EMF sees the cart speed.
    """

    J: float = 1.4e-5
    K_t: float = 0.05
    K_b: float = 0.05
    d_m: float = 1e-6
    R: float = 2.5
    L_m: float = 2.5e-3
    input_gain: float = 9.6
    torque_gain: float = 600.0
    coupling: str = "free"
    speed_ratio: float = 0.0

    def __post_init__(self) -> None:
        if self.coupling not in ("free", "cart"):
            raise SimulationError(f"motor coupling {self.coupling!r}: use 'free' or 'cart'")

    @property
    def n_states(self) -> int:
        """States per actuator: 2 (x1, x2) when free-running, 1 (x2) when geared to the cart.

        Returns
        -------
        int
            The motor states :func:`~lmict.symbolic.evaluate.simulation.simulate` integrates per actuated row.
        """
        return 2 if self.coupling == "free" else 1


@dataclass(frozen=True)
class MotorGain:
    """Static (DC) gains :math:`\\tau/v` of :class:`MotorModel` against the paper's :math:`-9.6`."""

    free_running: float
    stall: float
    interface: float
    electrical_time_constant: float
    poles: tuple[float, ...]

    def __str__(self) -> str:
        return (f"DC motor static gain tau/v: free-running (printed ODE, x1 unloaded) "
                f"{self.free_running:.5g} N/V, "
                f"stalled / cart at rest (x1 = 0) {self.stall:.5g} N/V; the interface v = -tau/9.6 assumes "
                f"{self.interface:.5g} N/V (ratios {self.free_running / self.interface:.4g} and "
                f"{self.stall / self.interface:.4g}); L/R = {self.electrical_time_constant:.3g} s, "
                f"poles {', '.join(f'{p:.4g}' for p in self.poles)} 1/s")


def motor_static_gain(motor: MotorModel | None = None) -> MotorGain:
    """Static gains of the printed DC-motor ODE from :math:`v` to :math:`\\tau`.

    Free-running (the printed ODE at steady state, :math:`\\dot x = 0`):
    :math:`x_1 = K_t x_2/d_m` and :math:`(R + K_bK_t/d_m)x_2 = -k_v v`, so

    .. math::

        \\frac{\\tau}{v} = -\\frac{600K_t k_v}{R + K_bK_t/d_m} \\approx -0.1151\\ \\mathrm{N/V}.

    Stalled, or geared to a cart at rest (:math:`x_1 = 0`):
    :math:`\\tau/v = -600K_tk_v/R = -115.2\\ \\mathrm{N/V} = 12 \\times (-9.6)`.

    Finding: neither equals the :math:`-9.6` N/V of :math:`v = -\\tau/9.6`; the algebraic interface
    is 83x the free-running gain and 1/12 of the stall gain, so the printed ODE (with the printed
    parameters) does not produce the printed relation.  The electrical lag :math:`L_m/R` = 1 ms is
    fast; the free-running motor behaves as a band-pass (zero at :math:`-d_m/J`).

    Parameters
    ----------
    motor : MotorModel, optional
        The motor (default: the printed one, ``MotorModel()``).

    Returns
    -------
    MotorGain
        Both static gains [N/V], the interface's -9.6 N/V, the electrical time constant :math:`L_m/R` [s] and the
        real parts of the poles of the (x1, x2) ODE [1/s].
    """
    mt = motor or MotorModel()
    kt = mt.torque_gain * mt.K_t
    free = -kt * mt.input_gain / (mt.R + mt.K_b * mt.K_t / mt.d_m)
    stall = -kt * mt.input_gain / mt.R
    A = np.array([[-mt.d_m / mt.J, mt.K_t / mt.J], [-mt.K_b / mt.L_m, -mt.R / mt.L_m]])
    poles = tuple(sorted(float(p) for p in np.real(np.linalg.eigvals(A))))
    return MotorGain(free_running=float(free), stall=float(stall), interface=-VOLTAGE_GAIN,
                     electrical_time_constant=mt.L_m / mt.R, poles=poles)

