"""The scene draws the learned viewpoint field: an arrow at each grid point where the
viewpoint networks turn the view by 1° or more, pointing toward where the camera would
look from; per browser, redrawn only on a new revision, switched off by the browser's
toggle, hidden while looking through the camera and never in the camera view.

The memories are stored as the service stores them (a version 2 state, through
``repository.replace_memory``) and read back by the scene from the database.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from support.polling import wait_until
from support.scene_helpers import RelayServer, admitted_client, scene_in_browser
from support.stored_memory import live_key, store_memory

from app.control.viewpoint_task import direction_angles
from app.learning.mran import MRAN
from app.learning.preference_networks import PreferenceNetworks
from app.learning.presets import preset_parameters
from app.scene import CellScene
from app.scene.scene_viewer import SceneViewer
from app.scene.stored_memories import StoredMemories
from app.scene.viewpoint_field import DRAW_THRESHOLD_RAD, nominal_camera
from app.scene.viewpoint_layer import ARROW_LENGTH_M, arrow_points
from app.service import Service

WIDTH_M = 0.08  # [m] σ of the taught units


def taught_places(service: Service) -> np.ndarray:
    """The paper's measurement points B and C [m, world]."""
    locations = service.cell.description.locations
    return np.array([locations["B"].position, locations["C"].position], dtype=float)


def mran_params(service: Service) -> dict[str, object]:
    """The service's M-RAN hyper-parameters (its preset and settings), as the scene's."""
    return {**preset_parameters(service.settings.mran_preset), **service.settings.mran_params}


def viewpoint_networks(
    service: Service,
    azimuth: tuple[float, float],
    elevation: tuple[float, float],
    places: np.ndarray | None = None,
    width: float = WIDTH_M,
) -> PreferenceNetworks:
    """A key's networks as a version 2 state holds them: an empty zoom network and one unit
    per taught place (B and C unless given) in each angle network (weights [rad])."""
    params = mran_params(service)
    places = taught_places(service) if places is None else np.asarray(places, dtype=float)
    widths = np.full(places.shape, width)
    return PreferenceNetworks(
        MRAN(3, **params),
        MRAN.from_units(places, widths, np.asarray(azimuth), **params),
        MRAN.from_units(places, widths, np.asarray(elevation), **params),
    )


def publish(service: Service, **cell_fields: object) -> None:
    """Replace the loop's snapshot by the next tick, its control step changed as given."""
    loop = service.control.core.loop
    snapshot = loop.snapshot
    report = dataclasses.replace(
        snapshot.report, cell=dataclasses.replace(snapshot.report.cell, **cell_fields)
    )
    loop.snapshot = dataclasses.replace(snapshot, tick=snapshot.tick + 1, report=report)


def steps_pass(scene: CellScene, count: int = 3) -> None:
    """Wait until the scene thread has run ``count`` more updates."""
    start = scene.stats().steps
    wait_until(lambda: scene.stats().steps >= start + count)


def drawn_revision(scene: CellScene, client_id: int) -> int | None:
    _, picture = scene.viewpoint.drawn_in(client_id)
    return None if picture is None else picture.revision


def arrows_of(scene: CellScene, client_id: int) -> np.ndarray:
    """The drawn arrows (N, 2, 3) [m, world], as sent to the browser."""
    handle, _ = scene.viewpoint.drawn_in(client_id)
    return np.asarray(handle.points, dtype=float)


def angles(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Azimuth and elevation [rad] of each row of ``vectors``."""
    unit = vectors / np.linalg.norm(vectors, axis=1, keepdims=True)
    return np.arctan2(unit[:, 1], unit[:, 0]), np.arcsin(unit[:, 2])


@pytest.fixture(scope="module")
def overview(scene: CellScene) -> Iterator[int]:
    """An operator's overview client, admitted as the relay admits one; its id."""
    client, client_id = admitted_client(scene, SceneViewer("ada", False, "cell"))
    yield client_id
    client.close()


def test_the_stored_memories_decode_a_version_2_state(service: Service) -> None:
    key = ("vera", "gripper")
    networks = viewpoint_networks(service, (0.3, -0.2), (-0.1, 0.25))
    networks.zoom = MRAN.from_units(
        taught_places(service)[:1], np.full((1, 3), 0.1), np.array([0.05]), **mran_params(service)
    )
    state = networks.to_state()
    assert state["version"] == 2
    store_memory(service, key, networks)
    memories = StoredMemories(service.repository, mran_params(service))
    memories.refresh(now=0.0)
    assert key in list(memories.keys())  # the keys with a stored network
    place = taught_places(service)[0]
    assert memories.network(key).predict_one(place) == pytest.approx(0.05)  # the zoom field's
    stored = memories.networks(key)
    assert stored.predict_viewpoint(place) == pytest.approx(networks.predict_viewpoint(place))
    assert stored.zoom.n_units == 1 and stored.has_viewpoint


def test_nothing_is_drawn_for_an_empty_or_a_zoom_only_memory(
    service: Service, scene: CellScene, overview: int
) -> None:
    wait_until(lambda: drawn_revision(scene, overview) == service.control.state().memory.committed_revision)
    assert scene.viewpoint.drawn_in(overview)[0] is None
    place = taught_places(service)[0]
    revision = store_memory(
        service,
        live_key(service),
        MRAN.from_units(  # 5 cm of zoom at B
            place[None], np.full((1, 3), 0.1), np.array([0.05])
        ),
    )
    wait_until(lambda: drawn_revision(scene, overview) == revision and scene.field.revision == revision)
    assert scene.field.shown_points > 0  # the zoom field shows, the viewpoint field not
    handle, picture = scene.viewpoint.drawn_in(overview)
    assert handle is None and picture.arrows.shape[0] == 0
    assert "none" in scene.controls[overview].viewpoint_legend.content


def test_arrows_start_at_the_taught_places_and_point_as_the_networks_turn_the_view(
    service: Service, scene: CellScene, overview: int
) -> None:
    cell = service.control.state().snapshot.report.cell
    applied = (0.2, -0.1)  # [rad] the controller has turned the camera by this
    publish(service, viewpoint_offset=applied)
    steps_pass(scene)
    networks = viewpoint_networks(service, (0.35, -0.2), (-0.15, 0.25))
    revision = store_memory(service, live_key(service), networks)
    wait_until(lambda: drawn_revision(scene, overview) == revision)
    arrows = arrows_of(scene, overview)
    starts, directions = arrows[:, 0], arrows[:, 1] - arrows[:, 0]

    # Drawn: exactly the arrow points whose offset reaches 1°, the taught places among them.
    _, picture = scene.viewpoint.drawn_in(overview)
    planes = arrow_points(picture.grid)  # every few grid planes along x
    assert set(np.round(planes[:, 0], 6)) < set(np.round(picture.grid.points[:, 0], 6))
    grid = picture.points
    np.testing.assert_array_equal(grid[: len(planes)], planes)  # then the units' centres
    offsets = np.array([networks.predict_viewpoint(p) for p in grid])
    expected = grid[np.hypot(offsets[:, 0], offsets[:, 1]) >= DRAW_THRESHOLD_RAD]
    assert 0 < len(expected) < len(grid) // 4
    assert starts.shape == expected.shape
    gaps = np.linalg.norm(starts[:, None, :] - expected[None, :, :], axis=2)
    assert gaps.min(axis=0).max() < 1e-5 and gaps.min(axis=1).max() < 1e-5  # float32 on the wire
    for place in taught_places(service):
        nearest = grid[np.argmin(np.linalg.norm(grid - place, axis=1))]
        assert np.min(np.linalg.norm(starts - nearest, axis=1)) < 1e-6
    np.testing.assert_allclose(np.linalg.norm(directions, axis=1), ARROW_LENGTH_M, rtol=1e-4)

    # The reference: the camera turned back about the target point by the applied offset.
    reference = nominal_camera(cell.camera_position, cell.target_position, applied)
    camera_angles = np.subtract(
        direction_angles(cell.camera_position, cell.target_position),
        direction_angles(reference, cell.target_position),
    )
    np.testing.assert_allclose(camera_angles, applied, atol=1e-9)
    assert np.linalg.norm(reference - cell.target_position) == pytest.approx(
        np.linalg.norm(cell.camera_position - cell.target_position)
    )

    # Each arrow: the direction toward that camera, turned by predict_viewpoint at its start.
    az, el = angles(directions.astype(float))
    az0, el0 = angles(reference - starts)
    learned = np.array([networks.predict_viewpoint(p) for p in starts])
    turn_az = np.angle(np.exp(1j * (az - az0)))  # wrapped to (−π, π]
    np.testing.assert_allclose(turn_az, learned[:, 0], atol=2e-4)  # float32 on the wire
    np.testing.assert_allclose(el - el0, learned[:, 1], atol=2e-4)
    assert scene.viewpoint.drawn_in(overview)[0].visible
    assert "°" in scene.controls[overview].viewpoint_legend.content


def test_a_viewpoint_taught_outside_the_work_volume_is_drawn_there(
    service: Service, scene: CellScene, overview: int
) -> None:
    taught = np.array([[1.2, -0.95, 0.9]])  # [m] the tool jogged off the work volume's side
    revision = store_memory(service, live_key(service), viewpoint_networks(service, (0.3,), (-0.4,), taught))
    wait_until(lambda: drawn_revision(scene, overview) == revision)
    starts = arrows_of(scene, overview)[:, 0]
    assert np.min(np.linalg.norm(starts - taught, axis=1)) < 1e-5  # an arrow at the place
    assert np.sum(np.linalg.norm(starts - taught, axis=1) < 2 * WIDTH_M) >= 5
    _, picture = scene.viewpoint.drawn_in(overview)
    assert picture.sample.peak == pytest.approx(np.hypot(0.3, 0.4), abs=1e-9)
    assert "largest turn 28.6°" in scene.controls[overview].viewpoint_legend.content


def test_the_field_is_redrawn_only_on_a_new_revision(
    service: Service, scene: CellScene, overview: int
) -> None:
    revision = store_memory(service, live_key(service), viewpoint_networks(service, (0.3, 0.0), (0.0, 0.2)))
    wait_until(lambda: drawn_revision(scene, overview) == revision)
    handle, _ = scene.viewpoint.drawn_in(overview)
    before, redraws = arrows_of(scene, overview), scene.viewpoint.redraws
    cell = service.control.state().snapshot.report.cell
    for shift in (0.05, 0.10, 0.15):  # the camera moves, ticks pass: no new revision
        publish(
            service,
            camera_position=cell.camera_position + np.array([0.0, shift, 0.0]),
            viewpoint_offset=(shift, 0.0),
        )
        steps_pass(scene, 2)
    assert scene.viewpoint.drawn_in(overview)[0] is handle
    assert scene.viewpoint.redraws == redraws
    np.testing.assert_array_equal(arrows_of(scene, overview), before)

    newer = store_memory(service, live_key(service), viewpoint_networks(service, (-0.3, 0.0), (0.0, 0.2)))
    wait_until(lambda: drawn_revision(scene, overview) == newer)
    assert scene.viewpoint.redraws == redraws + 1
    assert scene.viewpoint.drawn_in(overview)[0] is not handle


def test_each_browser_switches_the_arrows_off_and_on(
    service: Service, scene: CellScene, overview: int
) -> None:
    revision = store_memory(service, live_key(service), viewpoint_networks(service, (0.3, 0.1), (0.1, 0.2)))
    other, other_id = admitted_client(scene, SceneViewer("ada", False, "cell"))
    try:
        for client_id in (overview, other_id):
            wait_until(lambda c=client_id: drawn_revision(scene, c) == revision)
            wait_until(lambda c=client_id: scene.viewpoint.drawn_in(c)[0].visible)
        checkbox = scene.controls[other_id].viewpoint
        checkbox.value = False
        wait_until(lambda: not scene.viewpoint.drawn_in(other_id)[0].visible)
        steps_pass(scene)
        assert scene.viewpoint.drawn_in(overview)[0].visible  # the first browser keeps its own
        checkbox.value = True
        wait_until(lambda: scene.viewpoint.drawn_in(other_id)[0].visible)
    finally:
        other.close()


def test_looking_through_the_camera_hides_the_arrows(
    service: Service, scene: CellScene, overview: int
) -> None:
    revision = store_memory(service, live_key(service), viewpoint_networks(service, (0.3, 0.1), (0.1, 0.2)))
    wait_until(
        lambda: drawn_revision(scene, overview) == revision and scene.viewpoint.drawn_in(overview)[0].visible
    )
    scene.followers.set(overview, True)
    try:
        wait_until(lambda: not scene.viewpoint.drawn_in(overview)[0].visible)
    finally:
        scene.followers.set(overview, False)
    wait_until(lambda: scene.viewpoint.drawn_in(overview)[0].visible)


def test_the_camera_view_never_gets_the_arrows(service: Service, scene: CellScene, overview: int) -> None:
    revision = store_memory(service, live_key(service), viewpoint_networks(service, (0.3, 0.1), (0.1, 0.2)))
    client, client_id = admitted_client(scene, SceneViewer("ada", False, "camera"))
    try:
        wait_until(lambda: drawn_revision(scene, overview) == revision)
        steps_pass(scene, 5)
        assert scene.viewpoint.drawn_in(client_id) == (None, None)  # a clean camera image
    finally:
        client.close()


# -- in a browser ------------------------------------------------------------------------------
# Where the screenshot looks from and at [m, world]: beside the work volume, B and C in view.
SHOT_POSITION = (1.45, 0.85, 1.55)
SHOT_LOOK_AT = (1.95, -0.12, 0.95)
SHOT_PLACES = np.array([[2.05, 0.12, 1.07], [1.92, 0.38, 1.25]])  # C and above it, clear of the GR


def magenta_pixels(png: bytes) -> int:
    """How many pixels are of the magenta end of the arrows' colour scale (or near it)."""
    import io

    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    red, green, blue = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return int(((red > 120) & (green < 90) & (blue > 100)).sum())


@pytest.mark.browser
@pytest.mark.slow
def test_the_arrows_show_in_the_browser(
    relay: RelayServer, service: Service, scene: CellScene, chromium: Path
) -> None:
    folder = Path(os.environ.get("SCENE_SCREENSHOT_DIR", tempfile.mkdtemp()))
    folder.mkdir(parents=True, exist_ok=True)
    store_memory(service, live_key(service), MRAN(3))  # nothing learned yet
    with scene_in_browser(relay.http, scene, chromium, SHOT_POSITION, SHOT_LOOK_AT) as (page, client_id):
        wait_until(lambda: client_id in scene.controls, timeout=20)
        page.wait_for_timeout(1500)  # a few frames drawn
        without = magenta_pixels(page.screenshot())
        revision = store_memory(
            service,
            live_key(service),
            viewpoint_networks(service, (0.6, -0.5), (-0.3, 0.45), SHOT_PLACES, width=0.1),
        )
        wait_until(lambda: drawn_revision(scene, client_id) == revision, timeout=20)
        page.wait_for_timeout(1500)
        shot = page.screenshot(path=str(folder / "viewpoint-field.png"))
    assert magenta_pixels(shot) > without + 300  # the arrows are on the screen
