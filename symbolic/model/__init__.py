"""Layer 5, stage 1: the Lagrange-Euler model of a plant (:mod:`.plant`).

Bottom first: the coordinate names (:mod:`.coordinates`), the checks of a plant's input (:mod:`.validation`),
the Euler-Lagrange equations (:mod:`.lagrange`), the Lagrangian read from a robot description
(:mod:`.urdf`), the shift to an equilibrium (:mod:`.equilibrium`); :mod:`.plant` builds on them all.
"""
