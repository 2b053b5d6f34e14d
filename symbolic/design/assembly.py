"""A design from X and the gains: the Lyapunov matrix the law evaluates, the certificate, the law's rounding.

:func:`assemble` is where every design is finished, whether its gains come from the solver
(:func:`~lmict.symbolic.design.synthesis.synthesize`), from a saved file, or from elsewhere
(:func:`analyze`): :func:`lyapunov_matrix` rounds :math:`X^{-1}` to a double P
that provably keeps the law's ellipsoid inside the certified one, :func:`~lmict.symbolic.design.certificate.certify`
re-checks every claim in exact arithmetic, and :func:`with_rounding` adds the proved floating-point rounding of the
law that will evaluate it.

Analysis, :func:`analyze` and :func:`compose` below: certify a given Lyapunov matrix and given gains, with no
solver.  A design does not have to come from :func:`~lmict.symbolic.design.synthesis.synthesize`.  Gains found
by hand, by another tool, or by a decomposition of the plant are checked by :func:`analyze` with the same exact
certificate as a synthesized design: every LMI of (12)–(13) for :math:`X = P^{-1}` and
:math:`M_l = F_lX` decided in exact arithmetic, the ellipsoid :math:`\\bar e^TP\\bar e \\le 1` in the box,
:math:`|\\tau| \\le \\tau_{max}` through the certified :math:`\\mu`.  No SDP is solved, so the polytope may
have up to :data:`~lmict.symbolic.design.formulation.MAX_VERTICES` (:math:`2^{12}`) vertices.

:func:`compose` forms such a candidate for a plant made of subsystems (the error system (10) block
diagonal after the computed torque (9)): the subsystems' X and common gains, placed block-diagonally by
coordinate name.  Whether the candidate holds for the whole plant is then decided by :func:`analyze`
alone — nothing is inferred from the block structure.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from fractions import Fraction
from typing import Any

import numpy as np

from ..errors import DesignSpecError, InfeasibleDesignError
from ..machine.floating import RoundingClaim, rounding_claim
from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from .certificate import LMICheck, certify, formulation_of
from .controller import Controller
from .exactcheck import is_pd_fractions
from .formulation import Formulation
from .result import Design
from .solve import input_bound

log = logging.getLogger(__name__)

#: the proved rounding of the law that evaluates a design: ``rounding(design) -> RoundingClaim``
RoundingOf = Callable[[Design], RoundingClaim]


def assemble(poly: Polytope, spec: DesignSpec, X: np.ndarray, F: Sequence[np.ndarray], mu, mu_text: str, *,
             checks: Sequence[LMICheck] | None = None, solve_time: float = 0.0, n_lmis: int = 0,
             lmi_sizes: tuple[int, ...] = (), formulation: Formulation | None = None,
             P: np.ndarray | None = None, torque_box: Any = None,
             rounding: RoundingOf | None = None) -> Design:
    """A :class:`Design` from X and the gains, certified by :func:`~lmict.symbolic.design.certificate.certify`.

    ``P`` is the Lyapunov matrix the law evaluates (a saved design's, proved by
    :func:`check_lyapunov_matrix`); None computes it from X (:func:`lyapunov_matrix`).  ``torque_box``
    (:class:`~lmict.symbolic.design.torquebox.TorqueBox`): the torque claim is proved over it instead of the box.

    Parameters
    ----------
    poly : Polytope
        The polytope the gains were designed on (its vertices :math:`A_i, B_i` and the box).
    spec : DesignSpec
        The specification whose LMIs (12)–(13) and claims are certified.
    X : (n, n) ndarray
        The solution :math:`X \\succ 0` of the LMIs (symmetrized here), :math:`P \\approx X^{-1}`.
    F : sequence of (m, n) ndarray
        The PDC gains :math:`F_j = M_jX^{-1}` of (11), one per gain of the formulation (``r_gains``).
    mu : tuple of float, optional
        The input bound :math:`|u_k| \\le \\mu_k` the LMIs (13) were solved with; None: no input bound.
    mu_text : str
        How mu was obtained (shown in the report and saved in the design file).
    checks : sequence of LMICheck, optional
        The exact re-check already run on (X, F) (:func:`~lmict.symbolic.design.certificate.verify`); None runs it.
    solve_time : float
        Seconds the solver took (0 when no solver ran).
    n_lmis : int
        How many LMIs were solved (0: the number of checks).
    lmi_sizes : tuple of int
        Their sizes (empty: the distinct sizes of the checks, in order).
    formulation : Formulation, optional
        The relaxation and premises (None: the spec's, :func:`~lmict.symbolic.design.certificate.formulation_of`).
    P : (n, n) ndarray, optional
        The Lyapunov matrix the law evaluates; None: :func:`lyapunov_matrix` of X.
    torque_box : TorqueBox, optional
        The sub-box the torque claim is proved over (None: the box).
    rounding : callable, optional
        ``rounding(design) -> RoundingClaim`` of the law that evaluates the design (:func:`with_rounding`); None:
        the stabilizing law's.

    Returns
    -------
    Design
        The design with its certificate, the rounding of its law included.

    Raises
    ------
    DesignSpecError
        The number of gains is not the formulation's.
    InfeasibleDesignError
        X is too ill-conditioned for a P (:func:`lyapunov_matrix`).
    """
    f = formulation or formulation_of(poly, spec)
    Xs = 0.5 * (X + X.T)
    F = tuple(np.asarray(Fj, float) for Fj in F)
    if len(F) != f.r_gains:
        raise DesignSpecError(f"{len(F)} gains for {f.describe()}")
    P = lyapunov_matrix(Xs) if P is None else P
    cert = certify(poly, spec, Xs, F, mu, checks=checks, formulation=f, P=P, torque_box=torque_box)
    sizes = lmi_sizes or tuple(dict.fromkeys(c.size for c in cert.checks))   # distinct, in order, as synthesize
    d = Design(poly, spec, Xs, tuple(Fj @ Xs for Fj in F), P, F, mu, mu_text, cert, f, solve_time,
               n_lmis or len(cert.checks), sizes)
    return with_rounding(d, rounding)


def stabilizing_rounding(d: Design) -> RoundingClaim:
    """The proved rounding of the stabilizing law of ``d``: that of the instruction list of its
    :class:`~lmict.symbolic.design.controller.Controller` (:func:`~lmict.symbolic.machine.floating.rounding_claim`).

    Parameters
    ----------
    d : Design
        A design on a stabilization polytope (not a tracking one).

    Returns
    -------
    RoundingClaim
        The bounds on the rounding of tau and V over the box, and whether they fit the certificate's budget.
    """
    return rounding_claim(Controller(d))


def with_rounding(d: Design, rounding: RoundingOf | None = None) -> Design:
    """The design with the proved rounding of its law in the certificate (:mod:`lmict.symbolic.machine.floating`).

    The law whose instruction list is analysed is the caller's to say: the stabilizing
    :class:`~lmict.symbolic.design.controller.Controller` by default (:func:`stabilizing_rounding`); a variant
    with another law (the tracking law of :mod:`lmict.symbolic.tracking.design`) passes its own ``rounding``.

    Parameters
    ----------
    d : Design
        The design, its certificate without a rounding claim yet.
    rounding : callable, optional
        ``rounding(d) -> RoundingClaim``, the proved rounding of the law that evaluates ``d``; None: the
        stabilizing law's (:func:`stabilizing_rounding`).

    Returns
    -------
    Design
        ``d`` with ``certificate.rounding`` set and, when the rounding is not within its budget, a note saying so
        (the certificate then does not hold).

    Raises
    ------
    DesignSpecError
        ``d`` is a tracking design and no ``rounding`` was given (its law is not the stabilizing one).
    """
    if rounding is None:
        if d.polytope.sector.inversion.tracking:
            raise DesignSpecError("a tracking design's rounding is that of its tracking law: pass its rounding "
                                  "(lmict.symbolic.tracking.design.tracking_rounding)")
        rounding = stabilizing_rounding
    claim = rounding(d)
    notes = d.certificate.notes if claim.ok else (*d.certificate.notes, "the floating-point evaluation of the law "
                                                  f"is NOT within its budget: {claim.reason}")
    return replace(d, certificate=replace(d.certificate, rounding=claim, notes=notes))


#: relative inflations tried for P = (1 + c) fl(X^-1) until {e'Pe <= 1} lies inside {e'X^-1 e <= 1}
_P_INFLATIONS = (0.0, 2.0**-44, 2.0**-36, 2.0**-28, 2.0**-20)


def _inside_certified(P: np.ndarray, X: np.ndarray) -> bool:
    """Exactly: :math:`P \\succ X^{-1}`, i.e. :math:`[P, I; I, X] \\succ 0` (Schur complement in X > 0)."""
    n = X.shape[0]
    S = [[Fraction(float(P[i, j])) for j in range(n)] + [Fraction(int(i == j)) for j in range(n)] for i in range(n)]
    S += [[Fraction(int(i == j)) for j in range(n)] + [Fraction(float(X[i, j])) for j in range(n)] for i in range(n)]
    return is_pd_fractions(S)


def lyapunov_matrix(X: np.ndarray) -> np.ndarray:
    """The matrix P of :math:`V = \\bar e^TP\\bar e` that the law and the C evaluate.

    The LMIs prove the decay of :math:`\\bar e^TX^{-1}\\bar e`; P is the double matrix nearest to
    :math:`X^{-1}`, exactly symmetric, inflated by the least relative amount that makes
    :math:`P \\succ X^{-1}` hold in exact arithmetic, so that every state with :math:`\\bar e^TP\\bar e
    \\le 1` (the law's ellipsoid bit) lies in the certified ellipsoid.

    Parameters
    ----------
    X : (n, n) ndarray
        The solution :math:`X \\succ 0` of the LMIs (symmetric), in the unscaled error coordinates.

    Returns
    -------
    (n, n) ndarray
        P, exactly symmetric, with :math:`P \\succ X^{-1}` proved in exact rational arithmetic.

    Raises
    ------
    InfeasibleDesignError
        X is so ill-conditioned that no such P was found.
    """
    Pf = np.linalg.inv(X)
    Pf = 0.5 * (Pf + Pf.T)
    for c in _P_INFLATIONS:
        P = Pf * (1.0 + c) if c else Pf
        P = 0.5 * (P + P.T)
        if _inside_certified(P, X):
            return P
    raise InfeasibleDesignError("X is too ill-conditioned for a double matrix P >= X^-1 to be found (the "
                                "certified ellipsoid is degenerate); shrink the box or lower alpha")


def check_lyapunov_matrix(P: np.ndarray, X: np.ndarray) -> np.ndarray:
    """A saved P, accepted when it is exactly symmetric, near :math:`X^{-1}` (relative 1e-6) and
    :math:`P \\succ X^{-1}` holds in exact arithmetic (the decision: exact, the same on every machine).

    Parameters
    ----------
    P : (n, n) ndarray
        The Lyapunov matrix read from the design file.
    X : (n, n) ndarray
        The saved X (symmetrized), re-certified.

    Returns
    -------
    (n, n) ndarray
        ``P`` itself, once accepted.

    Raises
    ------
    DesignSpecError
        Any of these fails.
    """
    if not np.array_equal(P, P.T):
        raise DesignSpecError("the saved P is not exactly symmetric")
    with np.errstate(all="ignore"):
        dev = float(np.max(np.abs(P @ X - np.eye(X.shape[0]))))
    if not dev <= 1e-6:
        raise DesignSpecError(f"the saved P is not the inverse of X (|P X - I| = {dev:.3g}); re-run the design")
    if not _inside_certified(P, X):
        raise DesignSpecError("the ellipsoid of the saved P is not inside the certified one (P >= X^-1 fails "
                              "in exact arithmetic); re-run the design")
    return P


# ------------------------------------------------------------------ gains found otherwise
def analyze(poly: Polytope, spec: DesignSpec, X: np.ndarray, F: Sequence[np.ndarray], *,
            rounding: RoundingOf | None = None) -> Design:
    """Certify :math:`P = X^{-1}` and the PDC gains :math:`F_l` on the polytope, exactly as after a design.

    Parameters
    ----------
    poly : Polytope
        The vertices :math:`A_i, B_i` of (11).
    spec : DesignSpec
        Decay rate, actuator limit, outputs, x0 and the relaxation; the relaxation fixes how many gains
        there are (one for ``common``).
    X : ndarray
        :math:`P^{-1}`, symmetric positive definite, in the error-state order of the inversion.
    F : sequence of ndarray
        The gains, :math:`u = \\sum_l g_l F_l\\bar e`, each m x 2n.
    rounding : callable, optional
        As for :func:`assemble`: the proved rounding of the law that evaluates the design; None: the
        stabilizing law's. A tracking polytope needs its tracking law's
        (:func:`lmict.symbolic.tracking.design.tracking_rounding`), and is refused by name without it.

    Returns
    -------
    Design
        With its :class:`~lmict.symbolic.design.certificate.Certificate`; ``certified`` is False (and the notes
        say why) when a claim fails.

    Raises
    ------
    DesignSpecError
        X is not a finite symmetric positive definite matrix of the right size, or the gains have the
        wrong number, shape or non-finite entries; or a tracking polytope without ``rounding``.
    """
    n2, m = poly.A[0].shape[0], poly.B[0].shape[1]
    f = formulation_of(poly, spec)
    spec.check_sizes(n2, m)
    try:
        X = np.asarray(X, dtype=float)
        gains = tuple(np.asarray(Fj, dtype=float) for Fj in F)
    except (TypeError, ValueError):
        raise DesignSpecError("analysis: X and the gains must be arrays of numbers") from None
    if X.shape != (n2, n2):
        raise DesignSpecError(f"analysis: X (P^-1) must be {n2} x {n2}, got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise DesignSpecError("analysis: X has NaN or infinite entries")
    if not np.array_equal(X, X.T):
        raise DesignSpecError("analysis: X must be exactly symmetric (it is P^-1); symmetrize it first")
    if np.linalg.eigvalsh(X)[0] <= 0:
        raise DesignSpecError("analysis: X must be positive definite (it is P^-1)")
    if len(gains) != f.r_gains or any(Fj.shape != (m, n2) or not np.all(np.isfinite(Fj)) for Fj in gains):
        raise DesignSpecError(f"analysis: {f.describe()} needs {f.r_gains} finite gain(s) of shape {m} x {n2}, "
                              f"got {[Fj.shape for Fj in gains]}")
    mu, mu_text = input_bound(poly, spec)
    t0 = time.perf_counter()
    d = assemble(poly, spec, X, gains, mu, mu_text, formulation=f, rounding=rounding)
    log.info("analysis of %d vertices: certified %s", poly.r, d.certificate.certified)
    return replace(d, notes=("analysis of a given X and gains (no solver)",),
                   timings={"construct_s": 0.0, "solve_s": 0.0, "verify_s": time.perf_counter() - t0})


def compose(poly: Polytope, parts: Sequence[tuple[Design, Mapping[str, str]]]) -> tuple[np.ndarray, np.ndarray]:
    """A block-diagonal candidate (X, F) for ``poly`` from designs of its subsystems.

    Each part is a design with one (common) gain and a map from its error-state and torque names to the
    whole plant's (``{"e_theta": "e_theta3", "de_x": "de_x3", "x": "x3", ...}``).  Every error coordinate
    and every torque of the plant must be covered exactly once.

    Parameters
    ----------
    poly : Polytope
        The whole plant's polytope (its error-state and torque names are what the maps name).
    parts : sequence of (Design, mapping)
        Each subsystem's design (one common gain) and its renaming ``{subsystem name: plant name}`` of every
        error-state coordinate and torque.

    Returns
    -------
    X : (n, n) ndarray
        The subsystems' X placed block-diagonally (zero between blocks).
    F : (m, n) ndarray
        The common gain, each subsystem's gain in its torque rows and state columns.

    Raises
    ------
    DesignSpecError
        A part has scheduled gains, a name is unknown or covered twice, or one is left uncovered.
    """
    inv = poly.sector.inversion
    names, torques = list(inv.state_names), list(inv.torque_names)
    n2, m = len(names), len(torques)
    X, F = np.zeros((n2, n2)), np.zeros((m, n2))
    seen_s: set[int] = set()
    seen_t: set[int] = set()
    for k, (d, rename) in enumerate(parts):
        if len(d.F) != 1:
            raise DesignSpecError(f"compose: part {k} schedules {len(d.F)} gains; only a common gain composes")
        sub = d.polytope.sector.inversion
        try:
            idx = [names.index(rename[s]) for s in sub.state_names]
            tdx = [torques.index(rename[t]) for t in sub.torque_names]
        except (KeyError, ValueError) as err:
            raise DesignSpecError(f"compose: part {k} names {err} that the map or the plant "
                                  f"({', '.join(names + torques)}) does not have") from None
        if seen_s & set(idx) or seen_t & set(tdx):
            raise DesignSpecError(f"compose: part {k} covers a coordinate or torque another part covers")
        seen_s |= set(idx)
        seen_t |= set(tdx)
        X[np.ix_(idx, idx)] = d.X
        F[np.ix_(tdx, idx)] = d.F[0]
    if len(seen_s) != n2 or len(seen_t) != m:
        missing = [names[i] for i in range(n2) if i not in seen_s] + [torques[i] for i in range(m) if i not in seen_t]
        raise DesignSpecError(f"compose: no part covers {', '.join(missing)}")
    return X, F


__all__ = ["RoundingOf", "analyze", "assemble", "check_lyapunov_matrix", "compose", "lyapunov_matrix",
           "stabilizing_rounding", "with_rounding"]
