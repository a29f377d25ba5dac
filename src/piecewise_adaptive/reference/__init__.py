"""Desired joint trajectories q_d(t), q̇_d(t), q̈_d(t): the ``Reference`` interface and its kinds.

Kinds: ``Sinusoid``, ``Waypoints`` (a SciPy spline through points), ``Samples`` (a logged or
planned trajectory from a CSV or NPZ file), ``Fourier`` (identification excitation),
``Segments`` (point-to-point moves with the mode switches tied to them) and ``PickAndPlace``.
``check_limits`` checks a reference against a robot's joint limits; ``from_table`` reads the
``[reference]`` table of a scenario file and ``schedule_of`` gives the schedule tied to it.
Positions are in [rad] ([m] for prismatic joints), times in [s].
"""

from piecewise_adaptive.reference.base import Reference
from piecewise_adaptive.reference.fourier import Fourier
from piecewise_adaptive.reference.limits import JointLimit, check_configuration, check_limits, joint_limits
from piecewise_adaptive.reference.pick_and_place import PickAndPlace
from piecewise_adaptive.reference.piecewise import PiecewisePolynomial
from piecewise_adaptive.reference.samples import Samples, Smoothing
from piecewise_adaptive.reference.segments import Move, Profile, Segments
from piecewise_adaptive.reference.sinusoid import Sinusoid
from piecewise_adaptive.reference.table import from_table, schedule_of
from piecewise_adaptive.reference.waypoints import SplineKind, Waypoints

__all__ = [
    "Fourier",
    "JointLimit",
    "Move",
    "PickAndPlace",
    "PiecewisePolynomial",
    "Profile",
    "Reference",
    "Samples",
    "Segments",
    "Sinusoid",
    "Smoothing",
    "SplineKind",
    "Waypoints",
    "check_configuration",
    "check_limits",
    "from_table",
    "joint_limits",
    "schedule_of",
]
