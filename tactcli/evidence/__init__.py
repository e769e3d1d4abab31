"""Replayed test evidence shared by evaluate and explore: counter-based draws, evidence
banks and the model/dataset compatibility check."""
