"""Identification of an arm's parameters, or one working mode's, from what the robot recorded."""

from piecewise_adaptive.identification.base import BaseParameters, base_parameters
from piecewise_adaptive.identification.excitation import Excitation, exciting_trajectory
from piecewise_adaptive.identification.log import JointLog
from piecewise_adaptive.identification.log_files import match_joints, read_log, write_log
from piecewise_adaptive.identification.pipeline import identify
from piecewise_adaptive.identification.report import Holdout, Identification
from piecewise_adaptive.identification.signals import Signals, filtered
from piecewise_adaptive.identification.ticks import TickLog, to_ticks

__all__ = [
    "BaseParameters", "Excitation", "Holdout", "Identification", "JointLog", "Signals", "TickLog", "base_parameters",
    "exciting_trajectory", "filtered", "identify", "match_joints", "read_log", "to_ticks", "write_log",
]
