"""Layer 2: the exact structure of CasADi expressions, decided as proofs, never by sampling.

Structural identity and exact linear forms over atoms (:mod:`.atoms`), the sympy image of an expression and
its canonical form modulo :math:`\\sin^2 + \\cos^2 = 1` with rigorous arb bounds of a quotient
(:mod:`.proofs`), Taylor coefficients by power-series arithmetic (:mod:`.series`), and the trigonometric
normal form of a model (:mod:`.trig`).  It may import :mod:`lmict.symbolic.base` and
:mod:`lmict.symbolic.errors`, nothing above.
"""
