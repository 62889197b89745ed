"""The scene draws the camera's line of sight to the tool point: green when clear, red
when a body touches it, the blocking bodies highlighted in red until they no longer
block; per browser, never in the camera view, and nothing sent while the cell stands still.

The two cell states are real: the two-robot controller (occlusion avoidance off) settles
the camera on the tool with the GR's A1 at 0° (clear) and at 120°, where the GR's own arm
and tool changer stand between the camera and the tool point, as the line-of-sight module
measures them.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from support.polling import wait_until
from support.scene_helpers import RelayServer, admitted_client, scene_in_browser
from viser import transforms as tf

from app.control import CellController, CellStep
from app.control.camera_parameters import CameraControlParameters
from app.drivers.simulated_servo import SimulatedServo
from app.kinematics import CellConfiguration, CellModel
from app.kinematics.line_of_sight import LOS_START_M
from app.scene import CellScene
from app.scene.scene_viewer import SceneViewer
from app.scene.sight_line import BLOCKED_RGB, CLEAR_RGB
from app.service import Service

TOOL = "laser_vibrometer"
DT = 0.01  # [s]
SETTLE_TICKS = 400  # 4 s: the camera has turned onto the tool point and stands still


def settled_step(cell: CellModel, gr_a1_deg: float) -> CellStep:
    """The controller's step once the camera has settled on the tool, GR A1 at the angle."""
    cell.select_tool(TOOL)
    q = cell.neutral()
    q[cell.gr.q_slice.start + 3] = math.radians(gr_a1_deg)
    fr, gr = (
        SimulatedServo(r.lower, r.upper, r.velocity_limit, DT, q[r.q_slice]) for r in (cell.fr, cell.gr)
    )
    controller = CellController(cell, fr, gr, DT, CameraControlParameters(sight_avoidance=False))
    for _ in range(SETTLE_TICKS):
        step = controller.step(np.zeros(4), 1.0)
    return step


@pytest.fixture(scope="module")
def blocked(cell: CellModel) -> CellStep:
    """The tool in view, behind the GR's arm and tool changer."""
    step = settled_step(cell, 120.0)
    assert step.los_measured and step.los_in_view and not step.visible
    assert {"gr_link_3", "tool_changer"} <= set(step.los_blockers)
    return step


@pytest.fixture(scope="module")
def clear(cell: CellModel) -> CellStep:
    """The tool in view with nothing near the line of sight."""
    step = settled_step(cell, 0.0)
    assert step.visible and step.los_clearance_m > 0.05 and step.los_blockers == ()
    return step


def publish(service: Service, step: CellStep) -> None:
    """Replace the loop's snapshot by the next tick, whose control step is ``step``."""
    loop = service.control.core.loop
    snapshot = loop.snapshot
    report = dataclasses.replace(snapshot.report, cell=step)
    loop.snapshot = dataclasses.replace(snapshot, tick=snapshot.tick + 1, report=report, tool=TOOL)


def steps_pass(scene: CellScene, count: int = 3) -> None:
    """Wait until the scene thread has run ``count`` more updates."""
    start = scene.stats().steps
    wait_until(lambda: scene.stats().steps >= start + count)


def world(cell: CellModel, step: CellStep) -> CellConfiguration:
    """The step's configuration, from its joints, for an independent look at the poses."""
    q = cell.neutral()
    q[cell.fr.q_slice], q[cell.gr.q_slice] = step.fr_q, step.gr_q
    return CellConfiguration(cell, q)


def expected_segment(cell: CellModel, step: CellStep) -> np.ndarray:
    """From 2 cm in front of the camera to the tool point [m, world], by pinocchio."""
    configuration = world(cell, step)
    camera = configuration.frame_pose(cell.camera_frame)
    start = camera.translation + LOS_START_M * camera.rotation[:, 2]
    return np.stack([start, configuration.frame_position(cell.tool_frame)])


def line_colour(scene: CellScene, client_id: int) -> tuple[int, ...] | None:
    line, _ = scene.sight.drawn_in(client_id)
    if line is None or not line.visible:
        return None
    return tuple(int(c) for c in line.color)


def line_ends(scene: CellScene, client_id: int) -> np.ndarray:
    """The ends of the drawn line [m, world]: its cylinder's axis (local z) at ± height/2."""
    line, _ = scene.sight.drawn_in(client_id)
    axis = tf.SO3(np.asarray(line.wxyz)).as_matrix()[:, 2]
    centre, half = np.asarray(line.position), 0.5 * line.height
    return np.stack([centre - half * axis, centre + half * axis])


def blockers_drawn(scene: CellScene, client_id: int) -> set[str]:
    return set(scene.sight.drawn_in(client_id)[1])


@pytest.fixture(scope="module")
def overview(scene: CellScene) -> Iterator[int]:
    """An operator's overview client, admitted as the relay admits one; its id."""
    client, client_id = admitted_client(scene, SceneViewer("ada", False, "cell"))
    yield client_id
    client.close()


def test_a_blocked_line_is_red_its_blockers_highlighted_and_restored_when_clear(
    service: Service, scene: CellScene, overview: int, cell: CellModel, blocked: CellStep, clear: CellStep
) -> None:
    publish(service, blocked)
    wait_until(
        lambda: (
            line_colour(scene, overview) == BLOCKED_RGB
            and blockers_drawn(scene, overview) == set(blocked.los_blockers)
        )
    )
    _, highlights = scene.sight.drawn_in(overview)
    np.testing.assert_allclose(line_ends(scene, overview), expected_segment(cell, blocked), atol=1e-5)
    configuration = world(cell, blocked)
    pin.updateFramePlacements(cell.model, configuration.data)  # every link, not only the tracked
    for name, handle in highlights.items():  # each over its body, as the GR stands
        pose = configuration.frame_pose(cell.frame_id(name))
        np.testing.assert_allclose(handle.position, pose.translation, atol=1e-5)
        rotation = np.asarray(handle.wxyz)
        expected = np.asarray(_wxyz(pose.rotation))
        assert min(np.abs(rotation - expected).max(), np.abs(rotation + expected).max()) < 1e-5
        assert tuple(handle.color) == BLOCKED_RGB and handle.opacity < 1.0

    publish(service, clear)
    wait_until(lambda: line_colour(scene, overview) == CLEAR_RGB)
    _, highlights = scene.sight.drawn_in(overview)
    assert highlights == {}  # the blockers are back to their own colours
    np.testing.assert_allclose(line_ends(scene, overview), expected_segment(cell, clear), atol=1e-5)


def _wxyz(rotation: np.ndarray) -> tuple[float, ...]:
    return tuple(tf.SO3.from_matrix(rotation).wxyz)


def test_nothing_is_sent_while_the_cell_stands_still(
    service: Service, scene: CellScene, overview: int, blocked: CellStep
) -> None:
    publish(service, blocked)
    wait_until(
        lambda: (
            line_colour(scene, overview) == BLOCKED_RGB
            and blockers_drawn(scene, overview) == set(blocked.los_blockers)
        )
    )
    steps_pass(scene)
    sends = scene.sight.sends
    for _ in range(5):
        publish(service, blocked)  # new ticks, the same state
        steps_pass(scene, 2)
    assert scene.sight.sends == sends


def test_each_browser_switches_the_line_and_highlights_on_and_off(
    service: Service, scene: CellScene, overview: int, blocked: CellStep
) -> None:
    other, other_id = admitted_client(scene, SceneViewer("ada", False, "cell"))
    try:
        publish(service, blocked)
        for client_id in (overview, other_id):
            wait_until(
                lambda c=client_id: (
                    line_colour(scene, c) == BLOCKED_RGB
                    and blockers_drawn(scene, c) == set(blocked.los_blockers)
                )
            )
        checkbox = scene.controls[other_id].sight
        checkbox.value = False
        wait_until(lambda: line_colour(scene, other_id) is None and not blockers_drawn(scene, other_id))
        steps_pass(scene)
        assert line_colour(scene, overview) == BLOCKED_RGB  # the first browser keeps its own
        assert blockers_drawn(scene, overview) == set(blocked.los_blockers)
        checkbox.value = True
        wait_until(
            lambda: (
                line_colour(scene, other_id) == BLOCKED_RGB
                and blockers_drawn(scene, other_id) == set(blocked.los_blockers)
            )
        )
    finally:
        other.close()


def test_a_viewport_looking_through_the_camera_shows_no_line(
    service: Service, scene: CellScene, overview: int, blocked: CellStep
) -> None:
    publish(service, blocked)
    wait_until(lambda: line_colour(scene, overview) == BLOCKED_RGB)
    scene.followers.set(overview, True)  # what the browser's "look through" toggle does
    try:
        wait_until(lambda: line_colour(scene, overview) is None and not blockers_drawn(scene, overview))
    finally:
        scene.followers.set(overview, False)
    wait_until(
        lambda: (
            line_colour(scene, overview) == BLOCKED_RGB
            and blockers_drawn(scene, overview) == set(blocked.los_blockers)
        )
    )


def test_the_camera_view_never_draws_the_line(service: Service, scene: CellScene, blocked: CellStep) -> None:
    client, client_id = admitted_client(scene, SceneViewer("ada", False, "camera"))
    try:
        publish(service, blocked)
        steps_pass(scene, 5)
        assert scene.sight.drawn_in(client_id) == (None, {})  # a clean camera image
    finally:
        client.close()


def test_a_step_without_a_measured_line_of_sight_draws_none(
    service: Service, scene: CellScene, overview: int, blocked: CellStep
) -> None:
    publish(service, blocked)
    wait_until(lambda: line_colour(scene, overview) == BLOCKED_RGB)
    unmeasured = dataclasses.replace(
        blocked, los_measured=False, visible=True, los_clearance_m=math.inf, los_blockers=()
    )
    publish(service, unmeasured)
    wait_until(lambda: line_colour(scene, overview) is None and not blockers_drawn(scene, overview))
    publish(service, blocked)
    wait_until(lambda: line_colour(scene, overview) == BLOCKED_RGB)


# -- in a browser ------------------------------------------------------------------------------
# Where the screenshot looks from and at [m, world]: beside the GR, the red line across it.
SHOT_POSITION = (-1.4, -0.9, 2.1)
SHOT_LOOK_AT = (0.8, -0.1, 1.0)


def red_pixels(png: bytes) -> int:
    """How many pixels of the image are the blocked line's red (or its shaded tones)."""
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    red, green, blue = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return int(((red > 150) & (green < 80) & (blue < 80)).sum())


@pytest.mark.browser
@pytest.mark.slow
def test_the_red_line_shows_in_the_browser(
    relay: RelayServer, service: Service, scene: CellScene, blocked: CellStep, clear: CellStep, chromium: Path
) -> None:
    folder = Path(os.environ.get("SCENE_SCREENSHOT_DIR", tempfile.mkdtemp()))
    folder.mkdir(parents=True, exist_ok=True)
    with scene_in_browser(relay.http, scene, chromium, SHOT_POSITION, SHOT_LOOK_AT) as (page, client_id):
        publish(service, clear)
        wait_until(lambda: line_colour(scene, client_id) == CLEAR_RGB, timeout=20)
        page.wait_for_timeout(1500)  # a few frames drawn
        without = red_pixels(page.screenshot())
        publish(service, blocked)
        wait_until(
            lambda: (
                line_colour(scene, client_id) == BLOCKED_RGB
                and blockers_drawn(scene, client_id) == set(blocked.los_blockers)
            ),
            timeout=20,
        )
        page.wait_for_timeout(1500)
        shot = page.screenshot(path=str(folder / "line-of-sight.png"))
    assert red_pixels(shot) > without + 500  # the red line and highlights are on the screen
