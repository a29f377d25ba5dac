"""Matplotlib figures of a ``Result`` (``pa.plotting``, imported on first use: it needs matplotlib).

Every ``plot_*`` function returns the Figure and, given a ``path``, also saves it there (``save``); ``size`` is the
figure's (width, height) [in]; time axes are in [s], joint quantities in the joints' units.
"""

from piecewise_adaptive.plotting.figures import (
    plot_control_input,
    plot_error_comparison,
    plot_joint_tracking,
    plot_parameter_errors,
    plot_parameters,
    plot_result,
    plot_tracking_error,
    save,
    shade_modes,
)

__all__ = ["plot_control_input", "plot_error_comparison", "plot_joint_tracking", "plot_parameter_errors",
           "plot_parameters", "plot_result", "plot_tracking_error", "save", "shade_modes"]
