"""Identification of an arm's parameters, or one working mode's, from what the robot recorded."""

from piecewise_adaptive.identification.excitation import Excitation, exciting_trajectory
from piecewise_adaptive.identification.log import JointLog
from piecewise_adaptive.identification.log_files import match_joints, read_log, write_log
from piecewise_adaptive.identification.ticks import TickLog, to_ticks

__all__ = ["Excitation", "JointLog", "exciting_trajectory"]
__all__ += ["TickLog", "match_joints", "read_log", "to_ticks", "write_log"]
