"""Layer 8, stages 2-3: the partial inversion (9)-(10) and the exact sector model with its rigorous bounds.

Bottom first: the inversion (:mod:`.inversion`); the nonlinearities and the telescoping rows
(:mod:`.nonlinearity`), the sector model's data (:mod:`.sectormodel`), the search points (:mod:`.sampling`),
the proven merges of atoms (:mod:`.merge`); the error budget (:mod:`.errorbudget`) and the bounds
(:mod:`.bounds`); the exactness proof of a user factorization (:mod:`.exactness`) and the link of its z
(:mod:`.zlink`); the factorization (:mod:`.factorization`); the polytope of memberships (11)
(:mod:`.polytope`).
"""
