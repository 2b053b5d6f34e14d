"""Analysis: certify a given Lyapunov matrix and given gains, with no solver.

A design does not have to come from :func:`~lmict.symbolic.design.synthesis.synthesize`.  Gains found by hand, by
another tool, or by a decomposition of the plant are checked by :func:`analyze` with the same exact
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
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from ..errors import DesignSpecError
from ..problem.spec import DesignSpec
from ..sector.polytope import Polytope
from .certificate import formulation_of
from .synthesis import Design, assemble, input_bound

log = logging.getLogger(__name__)


def analyze(poly: Polytope, spec: DesignSpec, X: np.ndarray, F: Sequence[np.ndarray]) -> Design:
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

    Returns
    -------
    Design
        With its :class:`~lmict.symbolic.design.certificate.Certificate`; ``certified`` is False (and the notes
        say why) when a claim fails.

    Raises
    ------
    DesignSpecError
        X is not a finite symmetric positive definite matrix of the right size, or the gains have the
        wrong number, shape or non-finite entries.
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
    d = assemble(poly, spec, X, gains, mu, mu_text, formulation=f)
    log.info("analysis of %d vertices: certified %s", poly.r, d.certificate.certified)
    return replace(d, notes=("analysis of a given X and gains (no solver)",),
                   timings={"construct_s": 0.0, "solve_s": 0.0, "verify_s": time.perf_counter() - t0})


def compose(poly: Polytope, parts: Sequence[tuple[Design, Mapping[str, str]]]) -> tuple[np.ndarray, np.ndarray]:
    """A block-diagonal candidate (X, F) for ``poly`` from designs of its subsystems.

    Each part is a design with one (common) gain and a map from its error-state and torque names to the
    whole plant's (``{"e_theta": "e_theta3", "de_x": "de_x3", "x": "x3", ...}``).  Every error coordinate
    and every torque of the plant must be covered exactly once.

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
