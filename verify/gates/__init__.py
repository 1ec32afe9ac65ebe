"""CI gates: the baseline comparison, back-to-back equivalence of recorded signals, tolerances."""
