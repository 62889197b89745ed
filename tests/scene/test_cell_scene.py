"""The viser scene: loopback only, robots and camera follow the snapshots, the field
redraws on a new memory revision only, the units are drawn as they are, each browser
chooses its own field (an admin any operator's, anyone else only their own), and no
websocket gets in without the relay's admission."""

from __future__ import annotations

import dataclasses

import httpx
import numpy as np
import pytest
from support.polling import wait_until
from support.scene_helpers import ViserTestClient, admitted_client, client_message
from support.stored_memory import live_key, store_memory

from app.kinematics.configuration import CellConfiguration
from app.learning.mran import MRAN
from app.scene import CellScene, SceneError
from app.scene.field_grid import MAX_UNITS_DRAWN
from app.scene.scene_controls import LIVE
from app.scene.scene_viewer import SceneViewer
from app.service import Service


def publish(
    service: Service,
    *,
    fr_q: np.ndarray | None = None,
    gr_q: np.ndarray | None = None,
    tool: str | None = None,
) -> None:
    """Replace the loop's snapshot by the next tick with these joints (as the loop does)."""
    loop = service.control.core.loop
    snapshot = loop.snapshot
    cell = snapshot.report.cell
    cell = dataclasses.replace(
        cell,
        fr_q=cell.fr_q if fr_q is None else fr_q,
        gr_q=cell.gr_q if gr_q is None else gr_q,
    )
    report = dataclasses.replace(snapshot.report, cell=cell)
    loop.snapshot = dataclasses.replace(
        snapshot, tick=snapshot.tick + 1, report=report, tool=tool or snapshot.tool
    )


def steps_pass(scene: CellScene, count: int = 3) -> None:
    """Wait until the scene thread has run ``count`` more updates."""
    start = scene.stats().steps
    wait_until(lambda: scene.stats().steps >= start + count)


def world_pose(service: Service, fr_q: np.ndarray, gr_q: np.ndarray, frame: int) -> np.ndarray:
    q = service.cell.neutral()
    q[service.cell.fr.q_slice], q[service.cell.gr.q_slice] = fr_q, gr_q
    return CellConfiguration(service.cell, q).frame_pose(frame).homogeneous


def test_scene_refuses_a_host_that_is_not_loopback(service: Service) -> None:
    with pytest.raises(SceneError, match="loopback"):
        CellScene(service, host="0.0.0.0")


def test_scene_serves_viser_on_a_loopback_port(scene: CellScene) -> None:
    assert scene.running
    assert scene.port > 0
    page = httpx.get(f"http://127.0.0.1:{scene.port}/", timeout=10)
    assert page.status_code == 200
    assert page.text.lower().startswith("<!doctype html")


def test_robots_follow_changing_snapshots(service: Service, scene: CellScene) -> None:
    cell = service.control.state().snapshot.report.cell
    fr_q = cell.fr_q + np.deg2rad([10.0, -5.0, 5.0, 0.0, 10.0, 0.0])
    gr_q = cell.gr_q + np.array([0.1, -0.05, 0.05, 0.0, 0.0, 0.0, 0.0, 0.1, 0.0])
    publish(service, fr_q=fr_q, gr_q=gr_q)
    wait_until(
        lambda: scene.gr.q is not None and np.allclose(scene.gr.q, gr_q) and np.allclose(scene.fr.q, fr_q)
    )
    steps_pass(scene)
    camera = world_pose(service, fr_q, gr_q, service.cell.camera_frame)
    np.testing.assert_allclose(scene.camera.world_from_camera, camera, atol=1e-9)
    tool = world_pose(service, fr_q, gr_q, service.cell.tool_frame)  # the TCP of the tool
    np.testing.assert_allclose(scene.tool_body.tool_point(), tool[:3, 3], atol=1e-6)


def test_robots_are_not_redrawn_while_they_stand_still(service: Service, scene: CellScene) -> None:
    publish(service)
    steps_pass(scene)
    before = (scene.fr.updates, scene.gr.updates)
    for _ in range(3):
        publish(service)  # new ticks, same joints
        steps_pass(scene, 2)
    assert (scene.fr.updates, scene.gr.updates) == before


@pytest.fixture(scope="module")
def overview(scene: CellScene):
    """An admin's overview client, admitted as the relay admits one; its id."""
    client, client_id = admitted_client(scene, SceneViewer("admin", True, "cell"))
    yield client_id
    client.close()


def test_field_redraws_only_when_the_revision_changes(
    service: Service, scene: CellScene, overview: int
) -> None:
    snapshot = service.control.state().snapshot
    key = live_key(service)
    steps_pass(scene)
    wait_until(
        lambda: (
            scene.field.key == key
            and scene.field.revision == service.control.state().memory.committed_revision
        )
    )
    drawn = scene.field.redraws
    steps_pass(scene, 10)
    assert scene.field.redraws == drawn  # ten updates, no new revision: no redraw

    tool = snapshot.report.cell.tool_position
    revision = store_memory(
        service,
        key,
        MRAN.from_units(  # a 5 cm offset at the tool
            np.array([tool]), np.full((1, 3), 0.1), np.array([0.05])
        ),
    )
    wait_until(lambda: scene.field.revision == revision)
    assert scene.field.redraws == drawn + 1
    assert scene.field.total_units == 1
    assert scene.field.shown_points > 0  # the offset shows around the tool


def test_a_field_taught_outside_the_work_volume_shows_where_and_how_much(
    service: Service, scene: CellScene, overview: int
) -> None:
    taught = np.array([1.2, -0.95, 0.9])  # [m] the tool jogged off the work volume's side
    revision = store_memory(
        service, live_key(service), MRAN.from_units(taught[None], np.full((1, 3), 0.08), np.array([-0.4]))
    )
    wait_until(
        lambda: (
            scene.field.picture_of(overview) is not None
            and scene.field.picture_of(overview).revision == revision
        )
    )
    field = scene.field.picture_of(overview).field
    assert field.peak == pytest.approx(0.4, abs=0.005)  # what the memory holds, drawn
    assert np.min(np.linalg.norm(field.points - taught, axis=1)) < 0.02
    assert np.sum(np.linalg.norm(field.points - taught, axis=1) < 0.16) >= 20  # around it
    title = scene.controls[overview].title.content  # what the browser's panel says
    assert f"rev {revision}" in title and "1 units" in title and "-40.0 cm" in title


def _load_units(service: Service, key: tuple[str, str], count: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    centres = service.cell.description.sample_work_points(count, rng)
    widths = np.full((count, 3), 0.05)
    weights = rng.uniform(-0.1, 0.1, count)
    store_memory(service, key, MRAN.from_units(centres, widths, weights))


@pytest.mark.parametrize("count", [7, MAX_UNITS_DRAWN + 50])
def test_units_are_drawn_with_their_count_capped(
    service: Service, scene: CellScene, overview: int, count: int
) -> None:
    key = (live_key(service)[0], "gripper")
    _load_units(service, key, count, seed=count)
    controls = scene.controls[overview]
    controls.tool.value = "gripper"
    try:
        wait_until(
            lambda: (
                scene.field.key == key and scene.field.revision == service.repository.memory(*key).revision
            )
        )
        assert scene.field.total_units == count
        assert scene.field.shown_units == min(count, MAX_UNITS_DRAWN)
    finally:
        controls.tool.value = LIVE


def test_an_admin_may_choose_another_operators_field(
    service: Service, scene: CellScene, overview: int
) -> None:
    key = ("someone_else", live_key(service)[1])
    _load_units(service, key, 3, seed=1)
    controls = scene.controls[overview]
    wait_until(lambda: "someone_else" in controls.operator.options)
    controls.operator.value = "someone_else"
    try:
        wait_until(
            lambda: (
                scene.field.picture_of(overview) is not None and scene.field.picture_of(overview).key == key
            )
        )
        assert scene.field.picture_of(overview).units.total == 3
        assert "someone_else" in controls.title.content  # the browser's own legend says whose
    finally:
        controls.operator.value = LIVE
    live = (live_key(service)[0], key[1])
    wait_until(lambda: scene.field.picture_of(overview).key == live)


def test_an_operator_is_offered_only_their_own_field(service: Service, scene: CellScene) -> None:
    _load_units(service, ("someone_else", live_key(service)[1]), 3, seed=2)
    client, client_id = admitted_client(scene, SceneViewer("ada", False, "cell"))
    try:
        steps_pass(scene, 3)
        assert tuple(scene.controls[client_id].operator.options) == (LIVE, "ada")
    finally:
        client.close()


def test_each_browser_chooses_its_own_field(service: Service, scene: CellScene, overview: int) -> None:
    key = ("someone_else", live_key(service)[1])
    _load_units(service, key, 4, seed=3)
    other, other_id = admitted_client(scene, SceneViewer("admin", True, "cell"))
    controls = scene.controls[other_id]
    try:
        wait_until(lambda: "someone_else" in controls.operator.options)
        controls.operator.value = "someone_else"
        wait_until(
            lambda: (
                scene.field.picture_of(other_id) is not None and scene.field.picture_of(other_id).key == key
            )
        )
        steps_pass(scene, 3)
        live = live_key(service)
        assert scene.field.picture_of(overview).key == live  # the first browser kept its own
        assert scene.controls[overview].operator.value == LIVE
    finally:
        other.close()


def _gui_update(handle, value: object) -> bytes:
    """A GuiUpdateMessage for ``handle`` as any client of viser's port could send it."""
    return client_message("GuiUpdateMessage", uuid=handle._impl.uuid, updates={"value": value})


@pytest.mark.parametrize("value", ["bob", "", "x" * 20_000_000])
def test_a_field_the_viewer_may_not_choose_is_never_drawn(
    service: Service, scene: CellScene, value: str
) -> None:
    _load_units(service, ("bob", live_key(service)[1]), 3, seed=4)
    client, client_id = admitted_client(scene, SceneViewer("ada", False, "cell"))
    try:
        controls = scene.controls[client_id]
        client.send(_gui_update(controls.operator, value))
        steps_pass(scene, 5)
        live = live_key(service)
        assert scene.field.picture_of(client_id).key == live
        assert controls.operator.value == LIVE  # put back, for this browser only
        assert scene.stats().errors == 0
    finally:
        client.close()


def test_a_websocket_without_an_admission_is_closed_before_viser_reads_it(
    service: Service, scene: CellScene, overview: int
) -> None:
    refused = scene.refused
    controls = scene.controls[overview]
    intruder = ViserTestClient(f"ws://127.0.0.1:{scene.port}/")
    intruder.send(_gui_update(controls.operator, "someone_else"))
    wait_until(lambda: intruder.closed is not None)
    assert intruder.closed[0] == 1008
    assert intruder.received == 0  # not one message of the scene
    assert scene.refused == refused + 1
    steps_pass(scene, 3)
    assert controls.operator.value == LIVE  # its update never reached viser
    forged = ViserTestClient(f"ws://127.0.0.1:{scene.port}/", {"X-Scene-Admission": "guessed"})
    wait_until(lambda: forged.closed is not None)
    assert forged.closed[0] == 1008 and forged.received == 0


def test_an_admission_lets_one_websocket_in_once(scene: CellScene) -> None:
    key = scene.admit(SceneViewer("ada", False, "cell"))
    first = ViserTestClient(f"ws://127.0.0.1:{scene.port}/", {"X-Scene-Admission": key})
    try:
        wait_until(lambda: first.received > 0)
        again = ViserTestClient(f"ws://127.0.0.1:{scene.port}/", {"X-Scene-Admission": key})
        wait_until(lambda: again.closed is not None)
        assert again.closed[0] == 1008 and again.received == 0
        assert first.closed is None
    finally:
        first.close()


def test_tool_change_rebuilds_the_tool_body(service: Service, scene: CellScene) -> None:
    publish(service, tool="inspection_probe")
    try:
        wait_until(
            lambda: scene.tool_body.tool is not None and scene.tool_body.tool.name == "inspection_probe"
        )
    finally:
        publish(service, tool="laser_vibrometer")
    wait_until(lambda: scene.tool_body.tool.name == "laser_vibrometer")
