"""Layer 8, stages 2-3: partial inversion (9)-(10), the exact sector factorization, its proofs, the rigorous bounds of every nonlinearity and the polytope of memberships (11)."""
