"""Which LMIs a design solves: the relaxation of the PDC stability condition (12), and the gain premises.

A PDC law may schedule its gains on a subset S of the premises only: :math:`u = \\sum_l g_l(z_S)F_l\\bar e`
with the tensor-product memberships :math:`g_l` of the premises in S.  Writing a vertex i as
(a, k) — a the corner of the premises outside S, k the corner of those in S, so that
:math:`h_i = h^{\\bar S}_a g_k` — the closed loop is

.. math::

    \\dot V + 2\\alpha V = \\sum_a h^{\\bar S}_a \\sum_{k,l} g_k g_l\\,\\tilde e^T\\Gamma^a_{kl}\\tilde e,\\qquad
    \\Gamma^a_{kl} = A_{(a,k)}X + B_{(a,k)}M_l + (*) + 2\\alpha X,\\quad \\tilde e = X^{-1}\\bar e,

and any relaxation of the inner double sum, applied for every a, proves :math:`\\dot V < -2\\alpha V`:

* ``tuan``: S = all premises (the paper's (12)),
  :math:`\\tfrac{2}{r_S-1}\\Gamma_{kk} + \\Gamma_{kl} + \\Gamma_{lk} \\prec 0` for all k, l: :math:`r^2` LMIs;
* ``wang``: S = all, :math:`\\Gamma_{kk} \\prec 0`, :math:`\\Gamma_{kl} + \\Gamma_{lk} \\prec 0`: r(r+1)/2 LMIs;
* ``input``: S = the premises of B(z), Tuan's conditions over k, l for every a: :math:`r\\,r_S` LMIs;
* ``common``: S empty (one gain), :math:`\\Gamma^a \\prec 0` for every vertex: r LMIs.

``auto`` takes Tuan's relaxation up to :data:`AUTO_MAX_LMIS` stability LMIs, else 'input' up to
:data:`AUTO_INPUT_MAX`, else 'common', and says why (the choice and the reason are recorded in the
design file).  Every stability LMI is stored as integer coefficients on a few
terms (:class:`StabilityLMIs`), so that the conic assembly, the float check and the exact check read
the same description.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import DesignSpecError, ProblemSizeError

#: auto uses Tuan's relaxation up to this many stability LMIs, then 'input' up to AUTO_INPUT_MAX, then 'common'
AUTO_MAX_LMIS = 1024
AUTO_INPUT_MAX = 4096
#: beyond this many stability LMIs a design is refused (memory and time)
MAX_LMIS = 16384
#: beyond this many vertices even an analysis is refused
MAX_VERTICES = 4096
KINDS = ("tuan", "wang", "input", "common")


@dataclass(frozen=True)
class StabilityLMIs:
    """All stability LMIs :math:`S_n \\succ 0`, :math:`S_n = \\frac{1}{s_n}\\big(\\sum c\\,(A_vX + XA_v^T) + \\sum c\\,
    (B_vM_l + M_l^TB_v^T) + d\\,\\alpha X\\big)`, integer coefficients, up to 2 A-terms and 3 B-terms each."""

    ax_v: np.ndarray        # (N, 2) vertex of each A-term
    ax_c: np.ndarray        # (N, 2) integer coefficient (0: unused slot)
    bm_v: np.ndarray        # (N, 3) vertex of each B-term
    bm_l: np.ndarray        # (N, 3) gain of each B-term
    bm_c: np.ndarray        # (N, 3)
    x_c: np.ndarray         # (N,) integer coefficient of alpha X
    scale: np.ndarray       # (N,) positive integer s_n
    kappa: np.ndarray       # (N,) sum of |coefficients of the Gammas| / s_n (for the perturbation shift)
    names: tuple[str, ...]

    @property
    def count(self) -> int:
        """The number N of stability LMIs."""
        return int(self.scale.shape[0])


@dataclass(frozen=True)
class Formulation:
    """A relaxation and the gain premises (indices of z, in order) of a design."""

    kind: str
    premises: tuple[int, ...]
    p: int
    reason: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise DesignSpecError(f"relaxation {self.kind!r}: use one of {KINDS} or 'auto'")
        if sorted(set(self.premises)) != list(self.premises) or any(not 0 <= j < self.p for j in self.premises):
            raise DesignSpecError(f"gain premises {self.premises} must be distinct indices of z in 0..{self.p - 1}")

    @property
    def r(self) -> int:
        """The number of vertices, :math:`r = 2^p`."""
        return 2 ** self.p

    @property
    def r_gains(self) -> int:
        """Number of PDC gains: 2^|S|."""
        return 2 ** len(self.premises)

    @property
    def others(self) -> tuple[int, ...]:
        """The indices of z that are not gain premises, in order (the vertex corners a gain spans)."""
        return tuple(j for j in range(self.p) if j not in self.premises)

    def vertex(self, a: int, k: int) -> int:
        """The vertex index (MSB = z_1, the paper's h order) of corner a outside S and k inside S.

        Parameters
        ----------
        a : int
            The corner of the non-premise nonlinearities (:attr:`others`), in binary, MSB first.
        k : int
            The corner of the premises, in binary, MSB first (the gain index).

        Returns
        -------
        int
            The vertex index i in 0..r-1 (bit p-1-j of i is the corner of :math:`z_{j+1}`).
        """
        bits = [0] * self.p
        for pos, j in enumerate(self.others):
            bits[j] = (a >> (len(self.others) - 1 - pos)) & 1
        for pos, j in enumerate(self.premises):
            bits[j] = (k >> (len(self.premises) - 1 - pos)) & 1
        return int(sum(b << (self.p - 1 - j) for j, b in enumerate(bits)))

    def gain_of_vertex(self, i: int) -> int:
        """k: the corner of the gain premises that vertex i sits at.

        Parameters
        ----------
        i : int
            A vertex index in 0..r-1.

        Returns
        -------
        int
            The index of the gain :math:`F_k` scheduled at that vertex.
        """
        bits = [(i >> (self.p - 1 - j)) & 1 for j in range(self.p)]
        return int(sum(bits[j] << (len(self.premises) - 1 - pos) for pos, j in enumerate(self.premises)))

    def n_stability(self) -> int:
        """The number of stability LMIs of (12) under this relaxation.

        Returns
        -------
        int
            :math:`(r/r_s)\\,r_s(r_s+1)/2` for Wang's, :math:`(r/r_s)\\,r_s^2` otherwise (:math:`r_s` = ``r_gains``).
        """
        rs = self.r_gains
        if self.kind == "wang":
            return (self.r // rs) * rs * (rs + 1) // 2
        return (self.r // rs) * rs * rs

    @cached_property
    def stability(self) -> StabilityLMIs:
        """The stability LMIs of (12) under this relaxation, as integer coefficient tables (:class:`StabilityLMIs`)."""
        rows = []
        rs = self.r_gains
        for a in range(self.r // rs):
            if rs == 1:
                v = self.vertex(a, 0)
                rows.append(([(v, -1)], [(v, 0, -1)], -2, 1, 1.0, f"-Gamma_{v + 1}"))
                continue
            for k, l in itertools.product(range(rs), repeat=2):
                vk, vl = self.vertex(a, k), self.vertex(a, l)
                if self.kind == "wang":
                    if k > l:
                        continue
                    if k == l:
                        rows.append(([(vk, -1)], [(vk, k, -1)], -2, 1, 1.0, f"-G{vk + 1}{k + 1}"))
                    else:
                        rows.append(([(vk, -1), (vl, -1)], [(vk, l, -1), (vl, k, -1)], -4, 1, 2.0,
                                     f"-(G{vk + 1}{l + 1} + G{vl + 1}{k + 1})"))
                    continue
                s = rs - 1                    # Tuan scaled by s: -(2 G_kk + s (G_kl + G_lk)), integers
                if k == l:
                    rows.append(([(vk, -(2 + 2 * s))], [(vk, k, -(2 + 2 * s))], -2 * (2 + 2 * s), s, (2.0 + 2 * s) / s,
                                 f"-(2/(r-1) G{vk + 1}{k + 1} + 2 G{vk + 1}{k + 1})"))
                else:
                    rows.append(([(vk, -(2 + s)), (vl, -s)], [(vk, k, -2), (vk, l, -s), (vl, k, -s)],
                                 -2 * (2 + 2 * s), s, (2.0 + 2 * s) / s,
                                 f"-(2/(r-1) G{vk + 1}{k + 1} + G{vk + 1}{l + 1} + G{vl + 1}{k + 1})"))
        N = len(rows)
        ax_v, ax_c = np.zeros((N, 2), int), np.zeros((N, 2), int)
        bm_v, bm_l, bm_c = np.zeros((N, 3), int), np.zeros((N, 3), int), np.zeros((N, 3), int)
        x_c, scale, kappa = np.zeros(N, int), np.zeros(N, int), np.zeros(N)
        for n, (axs, bms, xc, s, kap, _) in enumerate(rows):
            for t, (v, c) in enumerate(axs):
                ax_v[n, t], ax_c[n, t] = v, c
            for t, (v, g, c) in enumerate(bms):
                bm_v[n, t], bm_l[n, t], bm_c[n, t] = v, g, c
            x_c[n], scale[n], kappa[n] = xc, s, kap
        return StabilityLMIs(ax_v, ax_c, bm_v, bm_l, bm_c, x_c, scale, kappa, tuple(r[-1] for r in rows))

    def describe(self) -> str:
        """One line: the relaxation, the gains and their premises, the number of LMIs and (for ``auto``) why.

        Returns
        -------
        str
            E.g. ``tuan relaxation, 4 gain(s) scheduled on z1, z2, 16 stability LMIs for r = 4 vertices``.
        """
        prem = ", ".join(f"z{j + 1}" for j in self.premises) or "none"
        return (f"{self.kind} relaxation, {self.r_gains} gain(s) scheduled on {prem}, {self.n_stability()} stability "
                f"LMIs for r = {self.r} vertices" + (f" ({self.reason})" if self.reason else ""))

    def to_dict(self) -> dict:
        """The formulation as JSON (the design file's ``formulation``).

        Returns
        -------
        dict
            ``relaxation``, ``gain_premises``, ``reason`` and ``n_stability_lmis``.
        """
        return {"relaxation": self.kind, "gain_premises": list(self.premises), "reason": self.reason,
                "n_stability_lmis": self.n_stability()}


def b_premises(zsym: ca.SX, B_of_z: ca.SX) -> tuple[int, ...]:
    """The premises that B(z) depends on (structurally).

    Parameters
    ----------
    zsym : casadi.SX (p, 1)
        The symbols of the nonlinearities.
    B_of_z : casadi.SX (n, m)
        The input matrix B(z) of the sector model.

    Returns
    -------
    tuple of int
        The indices j with B depending on :math:`z_j` (the premises of the ``input`` relaxation).
    """
    return tuple(j for j in range(zsym.numel()) if ca.depends_on(B_of_z, zsym[j]))


def formulation_for(relaxation: str, p: int, input_premises: tuple[int, ...], name: str = "") -> Formulation:
    """The formulation a spec's relaxation asks for; ``auto`` chooses by size and says why.

    Parameters
    ----------
    relaxation : {"auto", "tuan", "wang", "input", "common"}
        The spec's relaxation of (12).
    p : int
        The number of nonlinearities (:math:`r = 2^p` vertices).
    input_premises : tuple of int
        The premises B(z) depends on (:func:`b_premises`).
    name : str
        The plant's name, for the messages.

    Returns
    -------
    Formulation
        The relaxation asked for, or for ``auto`` the least conservative within :data:`AUTO_MAX_LMIS` (Tuan),
        :data:`AUTO_INPUT_MAX` (input) or :data:`MAX_LMIS` (common), with the reason.

    Raises
    ------
    ProblemSizeError
        More than :data:`MAX_VERTICES` vertices, or more than :data:`MAX_LMIS` stability LMIs for the relaxation
        asked for (the message names those that fit).
    """
    r = 2 ** p
    if r > MAX_VERTICES:
        raise ProblemSizeError(
            f"the sector model of {name!r} has p = {p} nonlinearities, so r = 2^{p} = {r} vertices (limit "
            f"{MAX_VERTICES}): too many even to check. Reduce p: a smaller box, other commanded coordinates "
            "(--commanded), or your own factorization with fewer z_j (--factorization FILE.py:FUNC)")
    cands = {"tuan": Formulation("tuan", tuple(range(p)), p), "wang": Formulation("wang", tuple(range(p)), p),
             "input": Formulation("input", tuple(input_premises), p), "common": Formulation("common", (), p)}
    if relaxation == "auto":
        limits = {"tuan": AUTO_MAX_LMIS, "input": AUTO_INPUT_MAX, "common": MAX_LMIS}
        for kind in ("tuan", "input", "common"):
            f = cands[kind]
            if f.n_stability() <= limits[kind] and (kind != "input" or len(input_premises) < p):
                why = (f"{f.n_stability()} stability LMIs; auto keeps Tuan's relaxation up to {AUTO_MAX_LMIS}"
                       if kind == "tuan" else
                       f"Tuan would need {cands['tuan'].n_stability()} LMIs, more than {AUTO_MAX_LMIS}"
                       + ("" if kind == "input" else f", and input {cands['input'].n_stability()} (limit "
                                                     f"{AUTO_INPUT_MAX})"))
                return Formulation(kind, f.premises, p, f"auto: {why}")
    f = cands[relaxation]
    if f.n_stability() > MAX_LMIS:
        fits = [k for k, c in cands.items() if c.n_stability() <= MAX_LMIS]
        raise ProblemSizeError(
            f"{name!r}: the {relaxation} relaxation needs {f.n_stability()} stability LMIs for r = 2^{p} = {r} "
            f"vertices (limit {MAX_LMIS}); use --relaxation " + " or ".join([*fits, "auto"]) +
            " (each is certified by the same exact check), or reduce p")
    return f
