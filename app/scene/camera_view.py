"""The FR camera in the scene: its view cone, the zoom distance, and views through it.

The camera frame is OpenCV-like (+Z the optical axis, +X right, +Y down in the image),
which is the convention of viser's frustums and of ``client.camera``; both take the
*vertical* field of view, derived here from the camera's horizontal one and aspect.
"""

from __future__ import annotations

import math

import numpy as np
import viser
from viser import transforms as tf

CAMERA_HFOV_DEG = 60.0  # horizontal field of view of the camera platform's camera [deg]
CAMERA_ASPECT = 4.0 / 3.0  # image width / height
FRUSTUM_DEPTH_M = 0.25  # [m] drawn depth of the view cone
FOLLOW_NEAR_M = 0.3  # [m] near plane while looking through the camera: clips the cone itself
LABEL_LIFT_M = 0.1  # [m] label above the optical axis, off the centre of the camera's view
DEFAULT_NEAR_M = 0.01  # viser's default near plane [m]
ZOOM_RGB = (250, 140, 20)


def vertical_fov(hfov_deg: float = CAMERA_HFOV_DEG, aspect: float = CAMERA_ASPECT) -> float:
    """Vertical field of view [rad] of a camera with horizontal fov ``hfov_deg`` [deg]."""
    return 2.0 * math.atan(math.tan(math.radians(hfov_deg) / 2.0) / aspect)


def frustum_scale(depth: float, fov: float, aspect: float = CAMERA_ASPECT) -> float:
    """viser's frustum ``scale`` for a cone ``depth`` [m] deep: viser normalises the cone
    to unit volume-like size, its depth being scale / cbrt(tan²(fov/2)·aspect/3)."""
    half = math.tan(fov / 2.0)
    return depth * (half * half * aspect / 3.0) ** (1.0 / 3.0)


class CameraView:
    """View cone at the camera pose, the optical axis out to the zoom distance, a label."""

    def __init__(self, server: viser.ViserServer, name: str = "/camera"):
        self.frame = server.scene.add_frame(name, show_axes=False)
        server.scene.add_camera_frustum(
            f"{name}/cone",
            fov=vertical_fov(),
            aspect=CAMERA_ASPECT,
            scale=frustum_scale(FRUSTUM_DEPTH_M, vertical_fov()),
            thickness=0.006,
            color=(30, 30, 200),
            cast_shadow=False,
            receive_shadow=False,
        )
        self.axis = server.scene.add_line_segments(
            f"{name}/zoom_axis",
            np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]]),
            ZOOM_RGB,
            thickness=0.008,
        )
        self.label = server.scene.add_label(
            f"{name}/zoom_label", "", position=(0.0, -LABEL_LIFT_M, 0.5), anchor="bottom-center"
        )
        self.target = server.scene.add_icosphere(
            "/camera_target", radius=0.02, color=ZOOM_RGB, cast_shadow=False
        )
        self.world_from_camera = np.eye(4)
        self.distance = 1.0  # [m] drawn length of the optical axis
        self._axis_length = -1.0

    def update(
        self,
        world_from_camera: np.ndarray,
        distance: float,
        learned_offset: float,
        target: np.ndarray,
    ) -> None:
        """Place the cone at the camera pose, the axis out to ``distance`` [m] (the measured
        camera-to-target distance) and the label with it and the ``learned_offset`` [m]."""
        self.world_from_camera = world_from_camera
        self.frame.wxyz = tf.SO3.from_matrix(world_from_camera[:3, :3]).wxyz
        self.frame.position = world_from_camera[:3, 3]
        self.target.position = np.asarray(target, dtype=float)
        self.distance = float(distance)
        if abs(self.distance - self._axis_length) >= 0.001:  # redraw the axis per millimetre
            self.axis.points = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, self.distance]]])
            self._axis_length = self.distance
        self.label.position = (0.0, -LABEL_LIFT_M, 0.5 * self.distance)  # camera −y is up
        self.label.text = f"zoom {self.distance:.2f} m (learned {100.0 * learned_offset:+.0f} cm)"


def look_through(client: viser.ClientHandle, world_from_camera: np.ndarray, distance: float) -> None:
    """Point ``client``'s viewport through the camera: same pose and vertical fov."""
    position = world_from_camera[:3, 3]
    forward = world_from_camera[:3, 2]
    down = world_from_camera[:3, 1]
    with client.atomic():
        client.camera.fov = vertical_fov()
        client.camera.near = FOLLOW_NEAR_M
        client.camera.position = position
        client.camera.look_at = position + max(distance, 0.1) * forward
        client.camera.up_direction = -down


def release_view(client: viser.ClientHandle) -> None:
    """Give the viewport back to the user's orbit controls (restores the near plane)."""
    client.camera.near = DEFAULT_NEAR_M
