"""The scene's GUI: whose learned field to show, what to draw, and the per-client
"look through the camera" toggle.

viser's server-wide GUI is shared by every connected browser, so the field choice is
one choice for all of them; the camera toggle is added per client (``client.gui``).
The scene thread reads the values; callbacks only record per-client wishes.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Sequence

import viser

LIVE = "(live)"  # dropdown choice: follow the control loop's current operator or tool
FOLLOW_LABEL = "Look through camera"


class SceneControls:
    """Dropdowns for the field's operator and tool, and visibility checkboxes."""

    def __init__(
        self,
        server: viser.ViserServer,
        tools: Sequence[str],
        operator_choices: Sequence[str] | None = None,
    ) -> None:
        self._operator_choices = None if operator_choices is None else tuple(operator_choices)
        with server.gui.add_folder("Show field of"):
            self.operator = server.gui.add_dropdown(
                "Operator", (LIVE, *(self._operator_choices or ())), initial_value=LIVE,
                hint="whose learned field to draw; (live): the operator in control",
            )
            self.tool = server.gui.add_dropdown(
                "Tool", (LIVE, *tools), initial_value=LIVE,
                hint="which tool's learned field to draw; (live): the mounted tool",
            )
        with server.gui.add_folder("Draw"):
            self.points = server.gui.add_checkbox("Field points", True)
            self.units = server.gui.add_checkbox("M-RAN units", True)
            self.trail = server.gui.add_checkbox("Tool trail", True)

    def selected_key(self, live_operator: str, live_tool: str) -> tuple[str, str]:
        """The (operator, tool) whose field to draw, given the loop's live pair."""
        operator = self.operator.value
        tool = self.tool.value
        return (live_operator if operator == LIVE else operator, live_tool if tool == LIVE else tool)

    def set_operator_choices(self, names: Sequence[str] | None) -> None:
        """Restrict the operator dropdown to ``names`` ([]: live only); None: every operator
        that has a memory (refreshed by :meth:`refresh_operators`)."""
        self._operator_choices = None if names is None else tuple(names)
        self._set_operator_options(self._operator_choices or ())

    def refresh_operators(self, keys: Iterable[tuple[str, str]]) -> None:
        """Offer the operators that have a memory, unless the choices are restricted."""
        if self._operator_choices is None:
            self._set_operator_options(sorted({operator for operator, _ in keys}))

    def _set_operator_options(self, names: Iterable[str]) -> None:
        options = (LIVE, *names)
        if tuple(self.operator.options) != options:
            self.operator.options = options  # resets the value to (live) if it left the list


class CameraFollowers:
    """Which clients look through the FR camera; a checkbox per client toggles it."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._following: dict[int, bool] = {}
        self._checkboxes: dict[int, viser.GuiCheckboxHandle] = {}

    def add_client(self, client: viser.ClientHandle, follow: bool = False) -> None:
        """Give ``client`` its own checkbox, initially ``follow``."""
        checkbox = client.gui.add_checkbox(
            FOLLOW_LABEL, follow, hint="view the cell as the operator's video monitor does"
        )

        @checkbox.on_update
        def _(event: viser.GuiEvent) -> None:
            self.set(client.client_id, bool(checkbox.value))

        with self._lock:
            self._checkboxes[client.client_id] = checkbox
            self._following[client.client_id] = follow

    def remove_client(self, client_id: int) -> None:
        """Forget a disconnected client."""
        with self._lock:
            self._following.pop(client_id, None)
            self._checkboxes.pop(client_id, None)

    def set(self, client_id: int, follow: bool) -> bool:
        """Start or stop following; returns whether the state changed."""
        with self._lock:
            changed = self._following.get(client_id, False) != follow
            self._following[client_id] = follow
            checkbox = self._checkboxes.get(client_id)
        if checkbox is not None and checkbox.value != follow:
            checkbox.value = follow
        return changed

    def following(self) -> set[int]:
        """Ids of the clients that look through the camera."""
        with self._lock:
            return {cid for cid, on in self._following.items() if on}
