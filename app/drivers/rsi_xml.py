"""The XML of KUKA RSI over Ethernet: the robot's ``<Rob>`` datagram and our ``<Sen>`` answer.

Each cycle the controller sends (KUKA.RobotSensorInterface manual, the Ethernet object's
``DEF_`` elements; the ROS-Industrial kuka_rsi_hw_interface documentation)::

    <Rob TYPE="KUKA"><RIst X=".." Y=".." Z=".." A=".." B=".." C=".."/><RSol .../>
      <AIPos A1=".." ... A6=".."/><ASPos A1=".." ... A6=".."/>
      <EIPos E1=".." .../><ESPos E1=".." .../>        (external axes, when configured)
      <Delay D="n"/><IPOC>123456789</IPOC></Rob>

AIPos/ASPos: actual and setpoint axis positions [deg]; EIPos/ESPos: external axes [mm] for
linear ones; Delay: the controller's count of late answers; IPOC: its timestamp, which the
answer echoes verbatim::

    <Sen Type="ImFree"><AK A1=".." ... A6=".."/><EK E1=".." E2=".." E3=".."/>
      <Stop>0</Stop><IPOC>123456789</IPOC></Sen>

``Stop`` feeds the context's Stop object (the Ethernet config's ``Stop`` receive element):
1 ends ``RSI_MOVECORR`` cleanly, as at the end of a program.

Everything from the network is refused with :class:`RsiPacketError` unless it is exactly
what we expect: the root element, an integer IPOC, a ``Delay`` count, every axis present,
finite numbers of a sane size, a datagram within :data:`MAX_DATAGRAM_BYTES`. XML is parsed with ``defusedxml``
(no entity expansion, no external references).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from xml.etree.ElementTree import Element

import defusedxml.ElementTree as SafeElementTree

#: Largest datagram read [bytes]: a full ``<Rob>`` with 6 external axes is about 700 bytes.
MAX_DATAGRAM_BYTES = 4096
#: Largest axis value accepted [deg] or [mm]; beyond it a value is nonsense, not a position.
MAX_ABS_AXIS_VALUE = 1.0e5
ARM_AXES = ("A1", "A2", "A3", "A4", "A5", "A6")
EXTERNAL_AXES = ("E1", "E2", "E3", "E4", "E5", "E6")
_IPOC_TEXT = re.compile(r"[0-9]{1,20}")  # a non-negative integer below 10**20 (> 2**64)
_DELAY_TEXT = re.compile(r"[0-9]{1,12}")


class RsiPacketError(ValueError):
    """A datagram that is not a valid RSI packet; the reason says what is wrong."""


@dataclass(frozen=True)
class RobotPacket:
    """One ``<Rob>`` datagram of the controller, checked.

    ``actual`` and ``setpoint`` map axis names (A1..A6 and the external axes asked for) to
    positions [deg] or [mm]; external setpoints fall back to the actual values when the
    controller sends no ``ESPos``.
    """

    ipoc: str  # the IPOC text exactly as received, to echo
    delay: int  # the controller's late-answer count (Delay D; a packet without it is refused)
    actual: dict[str, float]
    setpoint: dict[str, float]

    @property
    def ipoc_value(self) -> int:
        """The IPOC as an integer."""
        return int(self.ipoc)


@dataclass(frozen=True)
class SensorAnswer:
    """One ``<Sen>`` answer: the IPOC it echoes and the corrections [deg] or [mm] by axis."""

    sen_type: str
    ipoc: str
    corrections: dict[str, float]
    stop: bool = False  # <Stop>1</Stop>: end RSI_MOVECORR


def _root(datagram: bytes, tag: str) -> Element:
    if len(datagram) > MAX_DATAGRAM_BYTES:
        raise RsiPacketError(f"datagram of {len(datagram)} bytes exceeds {MAX_DATAGRAM_BYTES}")
    try:
        root = SafeElementTree.fromstring(datagram)
    except Exception as error:  # any parser failure on network bytes is a refusal
        raise RsiPacketError(f"not well-formed XML ({type(error).__name__})") from None
    if root.tag != tag:
        raise RsiPacketError(f"root element is <{str(root.tag)[:20]}>, expected <{tag}>")
    return root


def _number(text: str | None, what: str) -> float:
    if text is None:
        raise RsiPacketError(f"{what} is missing")
    try:
        value = float(text)
    except ValueError:
        raise RsiPacketError(f"{what} is not a number") from None
    if not math.isfinite(value) or abs(value) > MAX_ABS_AXIS_VALUE:
        raise RsiPacketError(f"{what} is not a finite number within ±{MAX_ABS_AXIS_VALUE:g}")
    return value


def _axes(root: Element, tag: str, names: Sequence[str]) -> dict[str, float] | None:
    element = root.find(tag)
    if element is None:
        return None
    return {name: _number(element.get(name), f"{tag} {name}") for name in names}


def _ipoc(root: Element) -> str:
    element = root.find("IPOC")
    text = (element.text or "").strip() if element is not None else ""
    if not _IPOC_TEXT.fullmatch(text):
        raise RsiPacketError("IPOC is missing or not a non-negative integer")
    return text


def parse_robot_packet(datagram: bytes, external_axes: Sequence[str] = ()) -> RobotPacket:
    """Parse and check a ``<Rob>`` datagram; ``external_axes``: the E axes it must carry.

    Raises :class:`RsiPacketError` for anything else than a complete, finite packet.
    """
    root = _root(datagram, "Rob")
    ipoc = _ipoc(root)
    actual = _axes(root, "AIPos", ARM_AXES)
    setpoint = _axes(root, "ASPos", ARM_AXES)
    if actual is None or setpoint is None:
        raise RsiPacketError("AIPos or ASPos is missing")
    if external_axes:
        external_actual = _axes(root, "EIPos", external_axes)
        if external_actual is None:
            raise RsiPacketError("EIPos is missing")
        external_setpoint = _axes(root, "ESPos", external_axes) or dict(external_actual)
        actual.update(external_actual)
        setpoint.update(external_setpoint)
    delay_element = root.find("Delay")
    if delay_element is None:
        # Every controller packet carries it (DEF_Delay of the Ethernet config). Without it
        # a packet cannot say whether it is a fresh RSI_ON, so it must never start a session.
        raise RsiPacketError("Delay is missing")
    text = (delay_element.get("D") or "").strip()
    if not _DELAY_TEXT.fullmatch(text):
        raise RsiPacketError("Delay D is not a non-negative integer")
    return RobotPacket(ipoc=ipoc, delay=int(text), actual=actual, setpoint=setpoint)


def _attributes(values: dict[str, float]) -> str:
    return " ".join(f'{name}="{value:.6f}"' for name, value in values.items())


def build_sensor_answer(
    sen_type: str, ipoc: str, corrections: dict[str, float], *, stop: bool = False
) -> bytes:
    """The ``<Sen>`` datagram: ``AK`` A1..A6 [deg], ``EK`` with the E axes present [mm], in
    axis order, the ``Stop`` flag, and the IPOC text echoed as given.
    """
    ak = {a: corrections[a] for a in ARM_AXES}
    ek = {e: corrections[e] for e in EXTERNAL_AXES if e in corrections}
    body = f"<AK {_attributes(ak)}/>"
    if ek:
        body += f"<EK {_attributes(ek)}/>"
    body += f"<Stop>{1 if stop else 0}</Stop>"
    return f'<Sen Type="{sen_type}">{body}<IPOC>{ipoc}</IPOC></Sen>'.encode("ascii")


def parse_sensor_answer(datagram: bytes, external_axes: Sequence[str] = ()) -> SensorAnswer:
    """Parse and check a ``<Sen>`` answer (the robot side's view, for the simulator)."""
    root = _root(datagram, "Sen")
    ipoc = _ipoc(root)
    corrections = _axes(root, "AK", ARM_AXES)
    if corrections is None:
        raise RsiPacketError("AK is missing")
    if external_axes:
        external = _axes(root, "EK", external_axes)
        if external is None:
            raise RsiPacketError("EK is missing")
        corrections.update(external)
    stop = root.find("Stop")
    stop_text = (stop.text or "").strip() if stop is not None else "0"
    if stop_text not in ("0", "1"):
        raise RsiPacketError("Stop is not 0 or 1")
    return SensorAnswer(
        sen_type=root.get("Type", ""), ipoc=ipoc, corrections=corrections, stop=stop_text == "1"
    )


def build_robot_packet(
    ipoc: int, actual: dict[str, float], setpoint: dict[str, float], delay: int, type_attribute: str = "KUKA"
) -> bytes:
    """A ``<Rob>`` datagram as a controller sends it (for the simulator and the tests).

    ``actual`` and ``setpoint`` hold A1..A6 and any external axes E1..E6 [deg] or [mm];
    the Cartesian elements carry zeros (the drivers do not use them).
    """

    def split(values: dict[str, float]) -> tuple[dict[str, float], dict[str, float]]:
        arm = {a: values[a] for a in ARM_AXES}
        external = {e: values[e] for e in EXTERNAL_AXES if e in values}
        return arm, external

    arm_actual, external_actual = split(actual)
    arm_setpoint, external_setpoint = split(setpoint)
    frame = 'X="0.0" Y="0.0" Z="0.0" A="0.0" B="0.0" C="0.0"'
    body = (
        f"<RIst {frame}/><RSol {frame}/><AIPos {_attributes(arm_actual)}/>"
        f"<ASPos {_attributes(arm_setpoint)}/>"
    )
    if external_actual:
        body += f"<EIPos {_attributes(external_actual)}/><ESPos {_attributes(external_setpoint)}/>"
    body += f'<Delay D="{delay}"/><IPOC>{ipoc}</IPOC>'
    return f'<Rob TYPE="{type_attribute}">{body}</Rob>'.encode("ascii")
