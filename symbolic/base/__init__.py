"""Layer 1, the ground floor: what every other layer uses and nothing mathematical.

Strict JSON numbers for the files lmict reads (:mod:`.jsonnum`), safe file output with a manifest of what lmict
wrote (:mod:`.output`), progress bars that only draw on a terminal (:mod:`.progress`), and the units of a
plant's coordinates with those derived from them (:mod:`.units`).  It imports nothing of lmict but
:mod:`lmict.symbolic.errors`.
"""
