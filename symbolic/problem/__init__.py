"""Layer 7: what a design asks of a plant: the box (:mod:`.box`), the specification of Remark 3 (:mod:`.spec`), and the design problem with its split (:mod:`.definition`)."""
