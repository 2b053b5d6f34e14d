"""Layer 5, stage 1: the Lagrange-Euler model of a plant (:mod:`.plant`), read from a robot description (:mod:`.urdf`) or shifted to an equilibrium (:mod:`.equilibrium`)."""
