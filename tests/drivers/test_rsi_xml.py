"""The RSI datagrams: round trips, and every kind of bad input refused with RsiPacketError."""

from __future__ import annotations

import contextlib
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.drivers.rsi_xml import (
    ARM_AXES,
    MAX_DATAGRAM_BYTES,
    RsiPacketError,
    build_robot_packet,
    build_sensor_answer,
    parse_robot_packet,
    parse_sensor_answer,
)

POSE = {"A1": 1.5, "A2": -90.25, "A3": 90.0, "A4": -0.125, "A5": 55.0, "A6": 349.0}
GANTRY = {"E1": 600.0, "E2": -1200.0, "E3": 1000.5}


def test_robot_packet_round_trip_with_external_axes_and_a_large_ipoc() -> None:
    actual = {**POSE, **GANTRY}
    setpoint = {k: v + 0.5 for k, v in actual.items()}
    datagram = build_robot_packet(2**62, actual, setpoint, delay=3)
    packet = parse_robot_packet(datagram, ("E1", "E2", "E3"))
    assert packet.ipoc == str(2**62) and packet.ipoc_value == 2**62 and packet.delay == 3
    assert packet.actual == pytest.approx(actual) and packet.setpoint == pytest.approx(setpoint)


def test_ipoc_text_is_kept_verbatim_and_echoed_verbatim() -> None:
    datagram = (
        b'<Rob Type="KUKA"><AIPos A1="0" A2="0" A3="0" A4="0" A5="0" A6="0"/>'
        b'<ASPos A1="0" A2="0" A3="0" A4="0" A5="0" A6="0"/><Delay D="0"/>'
        b"<IPOC> 000184467440737095516 </IPOC></Rob>"
    )
    with pytest.raises(RsiPacketError, match="IPOC"):  # 21 digits: beyond what a controller counts
        parse_robot_packet(datagram)
    packet = parse_robot_packet(datagram.replace(b"000184467440737095516", b"00184467440737095516"))
    assert packet.ipoc == "00184467440737095516"  # leading zeros kept: echoed as received
    answer = build_sensor_answer("ImFree", packet.ipoc, dict.fromkeys(ARM_AXES, 0.0))
    assert b"<IPOC>00184467440737095516</IPOC>" in answer


def test_sensor_answer_round_trip_orders_axes_and_carries_ek() -> None:
    corrections = {
        "E3": -3.0,
        "A6": 6.0,
        "E1": 1.0,
        "A1": -1.0,
        "A2": 2.0,
        "A3": 3.0,
        "A4": 4.0,
        "A5": 5.0,
        "E2": 2.5,
    }
    datagram = build_sensor_answer("ImFree", "42", corrections)
    assert datagram.startswith(b'<Sen Type="ImFree"><AK A1="-1.000000" A2=')
    assert b'<EK E1="1.000000" E2="2.500000" E3="-3.000000"/>' in datagram
    answer = parse_sensor_answer(datagram, ("E1", "E2", "E3"))
    assert answer.sen_type == "ImFree" and answer.ipoc == "42"
    assert answer.corrections == pytest.approx(corrections)


def test_a_six_axis_answer_has_no_ek() -> None:
    datagram = build_sensor_answer("ImFree", "7", dict.fromkeys(ARM_AXES, 0.0))
    assert b"<EK" not in datagram
    with pytest.raises(RsiPacketError, match="EK"):
        parse_sensor_answer(datagram, ("E1",))


def _valid() -> bytes:
    return build_robot_packet(123, POSE, POSE, 0)


@pytest.mark.parametrize(
    ("datagram", "reason"),
    [
        (b"", "well-formed"),
        (b"not xml at all", "well-formed"),
        (_valid().replace(b"<Rob", b"<Robot").replace(b"</Rob>", b"</Robot>"), "root element"),
        (_valid().replace(b"<IPOC>123</IPOC>", b""), "IPOC"),
        (_valid().replace(b"<IPOC>123</IPOC>", b"<IPOC>12a</IPOC>"), "IPOC"),
        (_valid().replace(b"<IPOC>123</IPOC>", b"<IPOC>-5</IPOC>"), "IPOC"),
        (_valid().replace(b"<IPOC>123</IPOC>", b"<IPOC>1.5</IPOC>"), "IPOC"),
        (_valid().replace(b'A2="-90.250000"', b'A2="nan"', 1), "finite"),
        (_valid().replace(b'A2="-90.250000"', b'A2="inf"', 1), "finite"),
        (_valid().replace(b'A2="-90.250000"', b'A2="1e400"', 1), "finite"),
        (_valid().replace(b'A2="-90.250000"', b'A2="1e12"', 1), "finite"),
        (_valid().replace(b'A2="-90.250000"', b'A2="ninety"', 1), "not a number"),
        (_valid().replace(b' A6="349.000000"', b"", 1), "AIPos A6 is missing"),
        (_valid().replace(b"<ASPos", b"<XSPos"), "ASPos"),
        (_valid().replace(b'<Delay D="0"/>', b""), "Delay is missing"),
        (_valid().replace(b'<Delay D="0"/>', b"<Delay/>"), "Delay D"),
        (_valid().replace(b'<Delay D="0"/>', b'<Delay D="x"/>'), "Delay"),
        (_valid().replace(b'<Delay D="0"/>', b'<Delay D="\xc2\xb2"/>'), "Delay"),  # a superscript 2
        (_valid() + b" " * MAX_DATAGRAM_BYTES, "exceeds"),
        (
            b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;&a;">]><Rob>&b;</Rob>',
            "well-formed",
        ),
    ],
)
def test_bad_robot_packets_are_refused(datagram: bytes, reason: str) -> None:
    with pytest.raises(RsiPacketError, match=reason):
        parse_robot_packet(datagram)


def test_external_axes_are_required_when_the_robot_has_them() -> None:
    with pytest.raises(RsiPacketError, match="EIPos"):
        parse_robot_packet(_valid(), ("E1", "E2", "E3"))
    only_actual = build_robot_packet(5, {**POSE, **GANTRY}, {**POSE, **GANTRY}, 0).replace(
        b"<ESPos", b"<XSPos"
    )
    packet = parse_robot_packet(only_actual, ("E1", "E2", "E3"))
    assert packet.setpoint["E2"] == -1200.0  # no ESPos: the actual external positions


def test_controllers_writing_type_in_either_case_are_accepted() -> None:
    for attribute in (b"TYPE", b"Type"):
        packet = parse_robot_packet(_valid().replace(b"TYPE", attribute))
        assert packet.ipoc == "123"


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=2 * MAX_DATAGRAM_BYTES))
def test_random_bytes_only_ever_raise_the_refusal(datagram: bytes) -> None:
    for parse in (parse_robot_packet, parse_sensor_answer):
        with contextlib.suppress(RsiPacketError):
            parse(datagram)


@settings(max_examples=300, deadline=None)
@given(
    st.integers(min_value=0, max_value=len(_valid())),
    st.binary(max_size=12),
    st.integers(min_value=0, max_value=8),
)
def test_mutated_packets_parse_to_finite_values_or_are_refused(
    position: int, insert: bytes, cut: int
) -> None:
    original = _valid()
    datagram = original[:position] + insert + original[position + cut :]
    try:
        packet = parse_robot_packet(datagram)
    except RsiPacketError:
        return
    values = list(packet.actual.values()) + list(packet.setpoint.values())
    assert len(values) == 12 and all(math.isfinite(v) for v in values)
    assert packet.ipoc.isdigit() and packet.delay >= 0
