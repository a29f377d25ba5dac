"""The compiled core of piecewise_adaptive (C++ on Pinocchio). Imported by piecewise_adaptive.native, not directly."""

import pinocchio  # noqa: F401  (loads the Pinocchio and boost.python libraries the core links against)

from piecewise_adaptive_core._core import (
    Law,
    Plant,
    absorb,
    accumulate,
    bregman,
    consistency_floor,
    detect_step,
    inside,
    interface,
    kinetic,
    largest_eigenvalue,
    metric_roots,
    pinocchio_version,
)

__all__ = ["Law", "Plant", "absorb", "accumulate", "bregman", "consistency_floor", "detect_step", "inside", "interface",
           "kinetic", "largest_eigenvalue", "metric_roots", "pinocchio_version"]
