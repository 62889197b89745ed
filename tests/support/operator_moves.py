"""What an operator does at the console, scripted over the websocket: arm, drive, teach."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np

from app.runtime.control_port import NOT_RESPONDING
from support.console_socket import ConsoleSocket

#: The halts of a loaded test machine, which cannot keep time: input that came late, a tick
#: that came late (the control process starved of the CPU), too many late ticks in a row,
#: and the web side's "not responding" (no state for over three periods), on which the
#: control process halts too.
STARVED = (
    "input older than",
    "input late: holding",
    "control loop stalled for",
    "control deadlines missed",
    NOT_RESPONDING,
)


@dataclass(frozen=True)
class Taught:
    """A zoom correction taught at one place, as the teaching cell showed it afterwards."""

    position: np.ndarray  # [m] the tool point where it was taught
    offset: float  # [m] the learned zoom offset there after the correction
    committed_revision: int  # the revision the cell reported committed after it


def arm(client: ConsoleSocket, timeout: float = 10.0) -> dict:
    """Release then hold the deadman until the state says running."""
    client.set_input(deadman=False)
    client.wait_for(lambda s: s["halt_reason"] == "deadman released", timeout=timeout)
    time.sleep(0.1)  # releases sent after the halt began (the first such state may predate them)
    client.set_input(deadman=True)
    return client.wait_for(lambda s: s["mode"] == "running", timeout=timeout)


#: What a test re-arms after: any halt (True), none (False: a halt fails it), or only the
#: halts of a loaded test machine ("starved", see :data:`STARVED`), which the loop rightly
#: stops on; any other halt fails it. Re-arming waits for the control process's own
#: "deadman released": one that stays silent fails the test.
Rearm = bool | Literal["starved"]


def _rearmed(client: ConsoleSocket, state: dict, rearm: Rearm) -> bool:
    """Re-arm after the halt ``state`` shows if ``rearm`` allows it (True), else fail."""
    reason = state["halt_reason"] or ""
    if rearm is True or (rearm == "starved" and any(cause in reason for cause in STARVED)):
        arm(client)
        return True
    raise AssertionError(
        f"halted: {reason} (at {state['gr']['tool_position']}, late ticks {state['late_ticks']})"
    )


def drive_to(client: ConsoleSocket, goal: np.ndarray, timeout: float = 30.0, *, rearm: Rearm = True) -> dict:
    """Steer the GR tool to ``goal`` [m] with the joystick, as an operator would,
    re-arming after a halt as ``rearm`` allows (see :data:`Rearm`)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        state = client.state
        if state["mode"] == "halted" and _rearmed(client, state, rearm):
            continue
        error = goal - np.array(state["gr"]["tool_position"])
        if np.linalg.norm(error) < 0.004:
            client.set_input(deadman=True)
            time.sleep(0.2)
            return client.state
        push = np.clip(error / 0.05, -1.0, 1.0)
        client.set_input(deadman=True, x=float(push[0]), y=float(push[1]), z=float(push[2]))
        time.sleep(0.02)
    state = client.state
    raise AssertionError(
        f"GR did not reach {goal}: at {state['gr']['tool_position']}, mode "
        f"{state['mode']} ({state['halt_reason']}), late ticks {state['late_ticks']}"
    )


def wait_committed(client: ConsoleSocket, quiet: float = 0.8, timeout: float = 15.0) -> dict:
    """The state once the committed revision has not changed for ``quiet`` [s]."""
    deadline = time.monotonic() + timeout
    last, since = client.state["memory"]["revision"], time.monotonic()
    while time.monotonic() < deadline:
        time.sleep(0.05)
        revision = client.state["memory"]["revision"]
        if revision != last:
            last, since = revision, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return client.state
    raise AssertionError(f"the committed revision kept changing for {timeout} s")


def teach(
    client: ConsoleSocket,
    place: np.ndarray,
    zoom: float,
    seconds: float,
    *,
    rearm: Rearm = True,
    timeout: float = 30.0,
) -> Taught:
    """Drive to ``place``, push the zoom axis to ``zoom`` for ``seconds`` of running time,
    let go, and wait until the correction is committed. A halt on the way or during the
    push is re-armed as ``rearm`` allows (see :data:`Rearm`), and the push goes on. Fails
    when the memory did not learn the push."""
    drive_to(client, place, timeout, rearm=rearm)
    pushed, halts = 0.0, 0  # [s] of push while running; halts met on the way
    deadline = time.monotonic() + 10.0 * seconds + 10.0
    while pushed < seconds:
        assert time.monotonic() < deadline, f"{halts} halts while pushing the zoom at {place}"
        state = client.state
        if state["mode"] == "halted":
            halts += 1
            _rearmed(client, state, rearm)
        client.set_input(deadman=True, zoom=zoom)
        began = time.monotonic()
        time.sleep(0.02)
        if client.state["mode"] == "running":
            pushed += time.monotonic() - began
    client.set_input(deadman=True)
    state = wait_committed(client)
    offset = state["zoom"]["learned_offset"]
    assert offset * np.sign(zoom) > 0.01, (
        f"teaching at {place} did not take: learned offset {offset:+.4f} m after a "
        f"{seconds} s push of {zoom:+.1f} ({halts} halts on the way, now {state['mode']}: "
        f"{state['halt_reason']}, revision {state['memory']['revision']})"
    )
    return Taught(np.array(state["gr"]["tool_position"]), offset, state["memory"]["revision"])
