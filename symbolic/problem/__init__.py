"""Layer 7: what a design asks of a plant.

The box (:mod:`.box`), the specification of Remark 3 (:mod:`.spec`), the ``uncertain=`` intervals of a robust
design (:mod:`.uncertain`), and the design problem with its split (:mod:`.definition`).
"""
