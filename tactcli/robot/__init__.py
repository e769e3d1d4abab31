"""Robots that move the fingertip; `rig` joins a robot and a sensor into taps at poses."""

from tactcli.robot.rig import Rig, make_rig

__all__ = ["Rig", "make_rig"]
