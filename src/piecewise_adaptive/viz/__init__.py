"""See runs in the browser with meshcat (``pa.viz``, imported on first use: it needs meshcat).

``animate`` plays a ``Result`` live or writes a self-contained HTML page; ``Viewer`` is a live viewer. The scene, the
meshes, the server and the headless browser used by the tests live in this package's modules.
"""

from piecewise_adaptive.viz.viewer import (
    ARM_TRIANGLES,
    MAX_FPS,
    MeshcatServer,
    Scene,
    Viewer,
    animate,
    frame_indices,
    robot_of,
    serving,
    skeleton,
    visual_geometry,
)

__all__ = ["ARM_TRIANGLES", "MAX_FPS", "MeshcatServer", "Scene", "Viewer", "animate", "frame_indices",
           "robot_of", "serving", "skeleton", "visual_geometry"]
