"""Perception and decision layers (paper Secs. 3.4.2-3.5.1), as pure functions on arrays.

- `likelihood`: the histogram measurement model, eqs. 1-2
- `bayes`: recursive Bayes update and marginals, eqs. 3-6
- `decision`: threshold stop rule and MAP decisions, eq. 7
- `active`: the repositioning policy toward a fixation point, eqs. 8-9
- `perceiver`: a stateful wrapper for online use, one tap at a time
"""
