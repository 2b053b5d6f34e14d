"""Layer 2: exact structure of CasADi expressions: atoms and linear forms, symbolic proofs of identities, power series, the trigonometric normal form."""
