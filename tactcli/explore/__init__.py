"""Control layer (paper Secs. 3.5.2-3.6): contour following and the two strategies.

- `control`: the exploratory move along the perceived edge (eq. 10), the forward
  model (eq. 12) and the weighted prior / weighted posterior (eqs. 11, 13-14)
- `engine`: contour following vectorised across contours, from replayed or live taps
- `sources`: where taps come from (a recorded test set, or a live rig)
- `metrics`: contour-averaged errors, closure, Hausdorff distance, corners
"""
