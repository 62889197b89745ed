"""The controller-side files in robots/krl agree with the cell file and the driver's defaults."""

from __future__ import annotations

import re

import pytest
from defusedxml import ElementTree

from app import ROBOTS_DIR
from app.drivers.rsi_mapping import robot_mapping
from app.kinematics import CellModel

KRL = ROBOTS_DIR / "krl"
PORTS = {"fr": 49152, "gr": 49153}  # the LCP_FR_RSI_PORT / LCP_GR_RSI_PORT defaults
NS = {"c": "RsiContext", "d": "RsiDriver"}


def _parameters(context, obj_type: str) -> dict[str, float | str]:
    obj = context.find(f"d:RsiObjects/d:RsiObject[@ObjType='{obj_type}']", NS)
    assert obj is not None, obj_type
    return {p.get("Name"): p.get("ParamValue") for p in obj.find("d:Parameters", NS)}


@pytest.mark.parametrize("robot", ["fr", "gr"])
def test_the_rsi_context_limits_are_the_cell_files(cell: CellModel, robot: str) -> None:
    mapping = robot_mapping(cell, robot)
    context = ElementTree.parse(KRL / f"lcp_rsi_{robot}.rsix").getroot()
    ethernet = _parameters(context, "Ethernet")
    assert ethernet["Timeout"] == "100" and (KRL / ethernet["ConfigFile"]).is_file()
    limits = _parameters(context, "AxisCorr")
    if mapping.external_axes:
        limits |= _parameters(context, "AxisCorrExt")
    monitor = _parameters(context, "AxisCorrMon")
    for axis, low, high in zip(mapping.axes, mapping.corr_min, mapping.corr_max, strict=True):
        assert float(limits[f"LowerLim{axis}"]) == low and float(limits[f"UpperLim{axis}"]) == high
        assert float(monitor[f"Max{axis}"]) >= max(-low, high)


@pytest.mark.parametrize("robot", ["fr", "gr"])
def test_the_ethernet_config_holds_on_and_carries_every_axis(cell: CellModel, robot: str) -> None:
    mapping = robot_mapping(cell, robot)
    root = ElementTree.parse(KRL / f"lcp_rsi_{robot}_ethernet.xml").getroot()
    assert root.findtext("CONFIG/PORT") == str(PORTS[robot])
    assert root.findtext("CONFIG/SENTYPE") == "ImFree" and root.findtext("CONFIG/ONLYSEND") == "FALSE"
    sent = {e.get("TAG") for e in root.iterfind("SEND/ELEMENTS/ELEMENT")}
    assert {"DEF_AIPos", "DEF_ASPos", "DEF_Delay"} <= sent
    assert ({"DEF_EIPos", "DEF_ESPos"} <= sent) == bool(mapping.external_axes)
    received = list(root.iterfind("RECEIVE/ELEMENTS/ELEMENT"))
    *corrections, stop = received
    tags = [e.get("TAG") for e in corrections]
    expected = [f"AK.A{i}" for i in range(1, 7)] + [f"EK.{e}" for e in mapping.external_axes]
    assert tags == expected
    assert all(e.get("HOLDON") == "1" and e.get("TYPE") == "DOUBLE" for e in corrections)
    assert [int(e.get("INDX")) for e in received] == list(range(1, len(expected) + 2))
    # The Stop channel: a late or missing value is no stop (HOLDON 0), and it feeds the
    # context's Stop object (its output index is the element's INDX - 1).
    assert (stop.get("TAG"), stop.get("TYPE"), stop.get("HOLDON")) == ("Stop", "BOOL", "0")
    context = ElementTree.parse(KRL / f"lcp_rsi_{robot}.rsix").getroot()
    stop_object = context.find("d:RsiObjects/d:RsiObject[@ObjType='Stop']", NS)
    assert stop_object is not None
    wire = stop_object.find("d:Inputs/d:Input", NS)
    assert wire.get("OutObjId") == "Ethernet_1" and int(wire.get("OutIdx")) == int(stop.get("INDX")) - 1


@pytest.mark.parametrize("robot", ["fr", "gr"])
def test_the_krl_program_starts_where_the_robot_stands_and_ends_cleanly(cell: CellModel, robot: str) -> None:
    mapping = robot_mapping(cell, robot)
    index = cell.fr if robot == "fr" else cell.gr
    dat = (KRL / f"lcp_rsi_{robot}.dat").read_text()  # the ready / home pose of the static limits
    start = dict(re.findall(r"([AE][1-6]) (-?[0-9.]+)", dat.split("XSTART=")[1]))
    expected = mapping.values_by_axis(mapping.to_rsi(cell.neutral()[index.q_slice]))
    for axis, value in expected.items():
        assert float(start[axis]) == pytest.approx(value, abs=1e-9)
    src = (KRL / f"lcp_rsi_{robot}.src").read_text()
    assert "PTP XSTART" not in src  # never a move to a fixed pose: the robot may stand anywhere
    steps = [
        "start = $AXIS_ACT_MEAS",
        "PTP $AXIS_ACT_MEAS",
        f'RSI_CREATE("lcp_rsi_{robot}", contId, FALSE)',
        "RSI_SETPUBLICPAR",
        "RSI_ON(#ABSOLUTE, #IPO_FAST)",
        "RSI_MOVECORR()",
        "RSI_OFF()",
        "RSI_DELETE(contId)",
    ]
    positions = [src.index(step) for step in steps]
    assert positions == sorted(positions)
    # Every correction limit is set around the measured start from the software limits.
    for number, axis in enumerate(ARM := [f"A{i}" for i in range(1, 7)], start=1):
        assert f'"LowerLim{axis}", $SOFTN_END[{number}] - start.{axis})' in src
        assert f'"UpperLim{axis}", $SOFTP_END[{number}] - start.{axis})' in src
    for number, axis in enumerate(mapping.external_axes, start=len(ARM) + 1):
        assert f'"AxisCorrExt_1", "LowerLim{axis}", $SOFTN_END[{number}] - start.{axis})' in src
    assert src.count("RSI_SETPUBLICPAR") == 2 * mapping.dof
    assert src.count("RSI_SETPUBLICPAR") == src.count("IF (ret <> RSIOK) THEN") - 3
