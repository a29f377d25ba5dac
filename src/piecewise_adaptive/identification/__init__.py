"""Identification of an arm's parameters, or one working mode's, from what the robot recorded."""

from piecewise_adaptive.identification.log import JointLog

__all__ = ["JointLog"]
