"""Sensory layer (paper Sec. 3.4.1): where taps come from.

`fingertip` holds the iCub fingertip's geometry, `simulator` a physical tap model.
"""
