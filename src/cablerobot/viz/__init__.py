"""Views of a robot: the 3-D scene as geometry, as an interactive plotly figure, as a PNG, animated.

- :mod:`cablerobot.viz.scene`: the scene's geometry in the world frame (frame anchors, pulleys with
  their swivel axes and wrapped arcs, cables from the model's leaving points, platform hull and axes,
  world axes, floor) and the force colour scale; numpy and scipy only.
- :mod:`cablerobot.viz.plotly_scene`: the scene as a plotly figure (one self-contained HTML file).
- :mod:`cablerobot.viz.animate`: handling runs (``handling_*.npz``) animated with a time slider.
- :mod:`cablerobot.viz.workspace`: a workspace result (``workspace.npz``) as points coloured by margin.
- :mod:`cablerobot.viz.png`: the scene as a static PNG through matplotlib's mplot3d.

plotly is optional (the ``view`` extra, ``pip install "cablerobot[view]"``) and imported only when a
figure is built.
"""

from cablerobot.viz.scene import (
    ForceScale,
    PulleyDrawing,
    Scene,
    build_scene,
    default_pose,
    force_scale,
    scene_forces,
)

__all__ = [
    "ForceScale",
    "PulleyDrawing",
    "Scene",
    "build_scene",
    "default_pose",
    "force_scale",
    "scene_forces",
]
