"""The model ↔ RSI axis mapping: sign and offset both ways, units, and the cell file's tables."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from app import ROBOTS_DIR
from app.drivers.rsi_mapping import AxisMapping, prismatic_joints, robot_mapping
from app.kinematics import CellModel, KinematicsError, RsiAxes, load_cell_description


def _mapping() -> AxisMapping:
    table = RsiAxes(
        axes=("E1", "A1", "A2"),
        sign=(1.0, -1.0, 1.0),
        offset=(-300.0, 10.0, 0.0),
        corr_min=(-1.0, -2.0, -3.0),
        corr_max=(1.0, 2.0, 3.0),
    )
    return AxisMapping.from_table(table, prismatic=(True, False, False))


def test_sign_offset_and_units_both_ways() -> None:
    mapping = _mapping()
    q = np.array([0.5, math.radians(30.0), math.radians(-45.0)])  # [m], [rad], [rad]
    rsi = mapping.to_rsi(q)
    assert rsi == pytest.approx([500.0 - 300.0, -30.0 + 10.0, -45.0])  # [mm], [deg], [deg]
    assert mapping.to_model(rsi) == pytest.approx(q)
    assert mapping.values_by_axis(rsi) == pytest.approx({"E1": 200.0, "A1": -20.0, "A2": -45.0})
    assert mapping.from_axis_values({"A2": 1.0, "E1": 2.0, "A1": 3.0}) == pytest.approx([2.0, 3.0, 1.0])
    assert mapping.external_axes == ("E1",)


def test_a_negative_sign_swaps_the_limits_and_rates_are_magnitudes() -> None:
    mapping = _mapping()
    low, high = mapping.limits_to_rsi(np.array([0.3, -math.pi / 2, -0.1]), np.array([2.2, math.pi / 4, 0.1]))
    assert low == pytest.approx([0.0, -45.0 + 10.0, -math.degrees(0.1)])
    assert high == pytest.approx([1900.0, 90.0 + 10.0, math.degrees(0.1)])
    assert mapping.rate_to_rsi(np.array([0.6, -math.pi, 1.0])) == pytest.approx([600.0, 180.0, 57.29578])


def test_the_table_must_fit_the_joints() -> None:
    table = RsiAxes(("A1",), (1.0,), (0.0,), (-1.0,), (1.0,))
    with pytest.raises(ValueError, match="1 axes for 2 joints"):
        AxisMapping.from_table(table, (False, False))


def test_the_cells_mappings_follow_the_model_joint_order(cell: CellModel) -> None:
    fr, gr = robot_mapping(cell, "fr"), robot_mapping(cell, "gr")
    assert fr.axes == ("A1", "A2", "A3", "A4", "A5", "A6") and fr.external_axes == ()
    assert gr.axes[:3] == ("E1", "E2", "E3") and gr.axes[3:] == fr.axes
    assert prismatic_joints(cell, cell.gr) == (True, True, True) + (False,) * 6
    # The GR's home in RSI units: gantry in mm, the arm at KUKA's HOME pose.
    home = gr.to_rsi(cell.neutral()[cell.gr.q_slice])
    assert home == pytest.approx([600.0, 0.0, 1000.0, 0.0, -90.0, 90.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("robot", ["fr", "gr"])
def test_axiscorr_limits_are_the_joint_range_around_the_start_pose(cell: CellModel, robot: str) -> None:
    mapping = robot_mapping(cell, robot)
    index = cell.fr if robot == "fr" else cell.gr
    start = mapping.to_rsi(cell.neutral()[index.q_slice])
    low, high = mapping.limits_to_rsi(index.lower, index.upper)
    assert mapping.corr_min == pytest.approx(low - start, abs=1e-9)
    assert mapping.corr_max == pytest.approx(high - start, abs=1e-9)


def _flange(cell: CellModel, axes_deg: list[float]) -> np.ndarray:
    q = cell.neutral()
    q[cell.fr.q_slice] = np.radians(axes_deg)
    data = cell.model.createData()
    pin.framesForwardKinematics(cell.model, data, q)
    base = pin.SE3(pin.rpy.rpyToMatrix(*cell.description.fr_base.rpy), np.array(cell.description.fr_base.xyz))
    world = data.oMf[cell.model.getFrameId("fr_flange")]
    return (base.inverse() * world).translation  # in the FR's base frame


def test_the_urdf_axes_turn_as_a_kuka_controllers_do(cell: CellModel) -> None:
    # KUKA HOME {A1 0, A2 -90, A3 90, A4 0, A5 0, A6 0}: upper arm up, forearm forward.
    home = _flange(cell, [0.0, -90.0, 90.0, 0.0, 0.0, 0.0])
    assert home == pytest.approx([0.26 + 0.67 + 0.158, 0.0, 0.675 + 0.68 + 0.035 * -1], abs=1e-6)
    # A1 positive turns the arm clockwise seen from above (KUKA's A1 axis points down).
    turned = _flange(cell, [90.0, -90.0, 90.0, 0.0, 0.0, 0.0])
    assert turned[0] == pytest.approx(0.0, abs=1e-9) and turned[1] < -1.0
    # A2 = 0 lowers the upper arm to horizontal, forward; A3 = 90 then points the forearm down.
    lowered = _flange(cell, [0.0, 0.0, 90.0, 0.0, 0.0, 0.0])
    assert lowered == pytest.approx([0.26 + 0.68 - 0.035, 0.0, 0.675 - 0.67 - 0.158], abs=1e-6)


def test_a_cell_file_without_rsi_tables_still_loads(tmp_path) -> None:
    text = (ROBOTS_DIR / "cell.toml").read_text()
    text = text[: text.index("[floor_robot.rsi]")]
    for name in ("floor_robot.urdf", "gantry_robot.urdf", "process_structure.urdf"):
        text = text.replace(f'"{name}"', f'"{ROBOTS_DIR / name}"')
    (tmp_path / "cell.toml").write_text(text)
    description = load_cell_description(tmp_path / "cell.toml")
    assert description.fr_rsi is None and description.gr_rsi is None
    with pytest.raises(ValueError, match=r"no \[gantry_robot.rsi\] table"):
        robot_mapping(CellModel(description), "gr")


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        (("sign = [1, 1, 1, 1, 1, 1]", "sign = [1, 1, 1, 1, 1, 2]"), "sign is 1 or -1"),
        (
            ('axes = ["A1", "A2", "A3", "A4", "A5", "A6"]', 'axes = ["A1", "A1", "A3", "A4", "A5", "A6"]'),
            "distinct",
        ),
        (
            ('axes = ["A1", "A2", "A3", "A4", "A5", "A6"]', 'axes = ["A1", "A2", "A3", "A4", "A5"]'),
            "differ in length",
        ),
        (("corr_min = [-185.0, -23.0,", "corr_min = [5.0, -23.0,"), "corr_min <= 0"),
    ],
)
def test_a_malformed_rsi_table_is_refused(tmp_path, change: tuple[str, str], reason: str) -> None:
    text = (ROBOTS_DIR / "cell.toml").read_text()
    assert change[0] in text
    (tmp_path / "cell.toml").write_text(text.replace(change[0], change[1], 1))
    with pytest.raises(KinematicsError, match=reason):
        load_cell_description(tmp_path / "cell.toml")
