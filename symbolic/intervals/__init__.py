"""Layer 4: rigorous interval arithmetic over CasADi expression graphs, every enclosure rounded outward.

The interval kernels of every operation (the arithmetic in :mod:`.ops`, the elementary functions in
:mod:`.elementary`, comparisons and logic in :mod:`.logic`), the float kernels and the tables by op code
(:mod:`.kernels`), the arb kernels of the rigorous reference (:mod:`.arb`), the instruction program of a CasADi
function evaluated on batches of boxes (:mod:`.program`), branch and bound over a box with sub-boxes split where
an operation leaves its domain (:mod:`.bnb`), and the enclosures the certificate uses: the range of an expression
and of a quotient with a removable singularity (:mod:`.enclosure`).  It may import :mod:`lmict.symbolic.expr` and
:mod:`lmict.symbolic.base` (and :mod:`lmict.symbolic.errors`), nothing above.
"""
