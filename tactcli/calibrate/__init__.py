"""Fitting the simulator to evidence: the paper's Sec. 4.1 figures or a recorded dataset."""
