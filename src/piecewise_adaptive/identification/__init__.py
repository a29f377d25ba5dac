"""Identification of an arm's parameters, or one working mode's, from what the robot recorded."""

from piecewise_adaptive.identification.excitation import Excitation, exciting_trajectory
from piecewise_adaptive.identification.log import JointLog

__all__ = ["Excitation", "JointLog", "exciting_trajectory"]
