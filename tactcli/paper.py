"""The paper's numbers, stated once: the defaults every stage and the CLI read.

Martinez-Hernandez et al. (2017), Secs. 3-4. A default that a user may change is a
config field initialised from here; the CLI shows the same value.
"""

from __future__ import annotations

import numpy as np

# Sec. 3.3: the data-collection grid.
ANGLE_STEP_DEG = 5.0  # 72 edge angles over 360 deg
N_ANGLES = 72
POSITION_STEP_MM = 0.2  # taps every 0.2 mm ...
POSITION_RANGE_MM = 18.0  # ... over 18 mm across the edge, grouped into 18 position classes
TAPS_PER_CLASS = 5
SECONDS_PER_TAP = 2.0  # a tap's 100 readings at 50 Hz (Sec. 3.2), moves aside
# Sec. 3.3: the circular object, sized so one 2 mm step turns the edge by 5 deg (eq. 12's shift).
CIRCLE_RADIUS_MM = 2.0 / np.radians(5.0)

# Sec. 4.1: the off-line Monte Carlo.
THRESHOLDS = tuple([round(0.05 * i, 2) for i in range(20)] + [0.99])  # 0, 0.05, ..., 0.99
ALPHAS = THRESHOLDS  # Sec. 4.2's forward-model weights, on the same grid
TRIALS = 10_000
MAX_TAPS = 50  # cap on taps per decision
FIXATION_MM = 0.0  # eq. 9's fixation point: the centre of the position range

# Secs. 3.5-3.6: contour following.
STEP_MM = 2.0  # eq. 10's exploratory move d
DELTA_DEG = 5.0  # eq. 12's forward shift per step
THRESHOLD = 0.9  # explore's default belief threshold
LIVE_THRESHOLD = 0.85  # Sec. 4.3's live runs
LIVE_ALPHA = 0.7
