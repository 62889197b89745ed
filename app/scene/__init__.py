"""The 3D scene of the cell (viser), updated from its own thread, never in the control loop."""

from app.scene.cell_scene import CellScene, SceneError

__all__ = ["CellScene", "SceneError"]
