"""Layer 4: rigorous interval arithmetic over CasADi expression graphs, every enclosure rounded outward.

The outward-rounded interval, float and arb kernels of every operation (:mod:`.ops`, :mod:`.arb`), the
instruction program of a CasADi function evaluated on batches of boxes (:mod:`.program`), branch and bound
over a box with sub-boxes split where an operation leaves its domain (:mod:`.bnb`), and the enclosures the
certificate uses: the range of an expression and of a quotient with a removable singularity
(:mod:`.enclosure`).  It may import :mod:`.expr` and :mod:`.base` (and :mod:`lmict.symbolic.errors`), nothing
above.
"""
