"""What each exception out of the control core answers with at the boundary."""

from __future__ import annotations

import logging

import pytest

from app.control import ControlError
from app.kinematics import KinematicsError
from app.learning import MRANError
from app.loop.errors import LoopBusyError, MovingError
from app.loop.joystick import JoystickError
from app.runtime.control_core import as_control_error
from app.runtime.control_port import CoreError
from app.store.repository import MemoryConflictError, StoreError


@pytest.mark.parametrize(
    ("error", "kind"),
    [
        (KinematicsError("unknown tool 'x'"), "not_found"),
        (MRANError("input must have 3 values"), "invalid"),
        (ControlError("a gain must be finite"), "invalid"),
        (StoreError("unknown operator 'nobody'"), "invalid"),
        (MemoryConflictError("bob", "camera", 1, 2), "invalid"),
        (JoystickError("axis x must be finite"), "invalid"),
        (MovingError("the robots are moving"), "refused"),
        (LoopBusyError("64 requests wait"), "unavailable"),
        (TimeoutError("no answer in 2 s"), "unavailable"),
    ],
)
def test_the_packages_refusals_keep_their_kind(error: Exception, kind: str) -> None:
    converted = as_control_error(error)
    assert converted.kind == kind
    assert converted.message == str(error)


@pytest.mark.parametrize("error", [TypeError("unsupported operand"), ValueError("x"), RuntimeError("y")])
def test_a_built_in_exception_is_a_fault_of_the_core_not_the_callers_mistake(
    error: Exception, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.ERROR, logger="app.runtime.control_core"):
        converted = as_control_error(error)
    assert converted.kind == "unavailable"
    assert type(error).__name__ in converted.message
    assert any(record.exc_info and record.exc_info[1] is error for record in caplog.records)


def test_a_core_error_passes_through_unchanged() -> None:
    error = CoreError("refused", "nothing to restart")
    assert as_control_error(error) is error
