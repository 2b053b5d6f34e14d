"""Layer 12: robust certificates over parameter intervals: the mismatch enclosure, the robust LMIs, the design, its file entry and the true-plant simulation."""
