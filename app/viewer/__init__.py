"""The Viser 3D view of the running stack."""

from app.viewer.controls import ParamPanel, add_control
from app.viewer.scene import Viewer, height_colours

__all__ = ["ParamPanel", "Viewer", "add_control", "height_colours"]
