"""tactcli: active tactile perception and contour following with robot fingertips.

Reproduces and extends Martinez-Hernandez et al., "Active sensorimotor control for
tactile exploration", Robotics and Autonomous Systems 87 (2017).

The paper's five layers live in:
  sensory    -> tactcli.sensor      (simulator, fingertip geometry)
  perception -> tactcli.perception  (likelihood eqs. 1-2, Bayes eqs. 3-6)
  decision   -> tactcli.perception.decision (stop rule and MAP, eq. 7)
  active     -> tactcli.perception.active   (repositioning policy, eqs. 8-9)
  control    -> tactcli.explore     (exploratory moves and strategies, eqs. 10-14)
"""

__version__ = "0.1.0"
