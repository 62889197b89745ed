"""Each browser's own GUI in the scene: whose learned field to show, what to draw, and
the "look through the camera" toggle.

Every control is per client (``client.gui``): what one browser chooses changes that
browser's scene only. A client can send any value for any of its GUI elements (viser
applies it to the handle before any callback runs), so the scene thread never uses a
value as it arrives: :meth:`ClientControls.selected_key` checks it against what *this
viewer* may choose, a small set the scene computed itself, and puts anything else back to
``(live)``. Only an admin may choose another operator's field.
"""

from __future__ import annotations

import builtins
import threading
from collections.abc import Iterable, Sequence

import viser

from app.scene.colour_scale import legend_html
from app.scene.scene_viewer import SceneViewer

LIVE = "(live)"  # dropdown choice: follow the control loop's current operator or tool
FOLLOW_LABEL = "Look through camera"
NO_FIELD_TITLE = "<div><b>Learned zoom field</b> (no network yet)</div>"  # html


class ClientControls:
    """One browser's dropdowns for the field's operator and tool, its visibility
    checkboxes and its field legend."""

    def __init__(
        self, client: viser.ClientHandle, tools: Sequence[str], viewer: SceneViewer, legend_limit: float
    ) -> None:
        self.client_id = client.client_id
        self.viewer = viewer
        self._tools = frozenset(tools)
        self._operators: frozenset[str] = frozenset({viewer.name})
        gui = client.gui
        # The share button would open a public tunnel to the cell: never. A small panel, its
        # choices folded: in the console's frame it covers little of the cell.
        gui.configure_theme(show_share_button=False, control_width="small")
        # What was learned first: in the console's small frame the panel's top is what shows.
        with gui.add_folder("Learned field"):
            self.title = gui.add_html(NO_FIELD_TITLE)  # wraps within the panel
            self.legend = gui.add_html(legend_html(legend_limit))
            self.viewpoint_legend = gui.add_html("")
        with gui.add_folder("Show field of", expand_by_default=False):
            self.operator = gui.add_dropdown(
                "Operator",
                (LIVE, viewer.name),
                initial_value=LIVE,
                hint="whose learned field to draw; (live): the operator in control",
            )
            self.tool = gui.add_dropdown(
                "Tool",
                (LIVE, *tools),
                initial_value=LIVE,
                hint="which tool's learned field to draw; (live): the mounted tool",
            )
        with gui.add_folder("Draw", expand_by_default=False):
            self.points = gui.add_checkbox("Field points", True)
            self.units = gui.add_checkbox("M-RAN units", True)
            self.trail = gui.add_checkbox("Tool trail", True)
            self.sight = gui.add_checkbox(
                "Line of sight",
                True,
                hint="camera to tool point: green when clear, red when blocked, the blockers in red",
            )
            self.viewpoint = gui.add_checkbox(
                "Viewpoint field",
                True,
                hint="arrows toward where the camera would look from, by the learned viewpoint",
            )

    @property
    def operator_choices(self) -> tuple[str, ...]:
        """The operators this viewer may choose (besides ``(live)``)."""
        return tuple(sorted(self._operators))

    def offer_operators(self, keys: Iterable[tuple[str, str]]) -> None:
        """Offer an admin every operator that has a memory; anyone else only themselves."""
        names = {self.viewer.name}
        if self.viewer.admin:
            names |= {operator for operator, _ in keys}
        if names == self._operators:
            return
        self._operators = frozenset(names)
        self.operator.options = (LIVE, *self.operator_choices)  # resets a value that left

    def selected_key(self, live_operator: str, live_tool: str) -> tuple[str, str]:
        """The (operator, tool) whose field to draw; a value the viewer may not choose
        (whatever the browser sent) is put back to ``(live)`` and not used."""
        operator = self.operator.value
        if operator != LIVE and operator not in self._operators:
            self.operator.value = LIVE  # type: ignore[misc]  # viser: the setter is the subclass's
            operator = LIVE
        tool = self.tool.value
        if tool != LIVE and tool not in self._tools:
            self.tool.value = LIVE  # type: ignore[misc]  # viser: the setter is the subclass's
            tool = LIVE
        return (live_operator if operator == LIVE else operator, live_tool if tool == LIVE else tool)

    def shows(self) -> tuple[bool, bool, bool]:
        """(field points, units, trail) this viewer wants drawn."""
        return bool(self.points.value), bool(self.units.value), bool(self.trail.value)

    def shows_sight(self) -> bool:
        """Whether this viewer wants the line of sight and its blockers drawn."""
        return bool(self.sight.value)

    def shows_viewpoint(self) -> bool:
        """Whether this viewer wants the learned viewpoint field drawn."""
        return bool(self.viewpoint.value)

    def describe_viewpoint(self, legend: str) -> None:
        """Show the drawn viewpoint field's legend line (sent only on a change)."""
        if self.viewpoint_legend.content != legend:
            self.viewpoint_legend.content = legend

    def describe_field(self, title: str, legend: str) -> None:
        """Show the drawn field's title and colour legend (sent only on a change)."""
        if self.title.content != title:
            self.title.content = title
        if self.legend.content != legend:
            self.legend.content = legend


class CameraFollowers:
    """Which clients look through the FR camera; a checkbox per overview client toggles
    it, the camera view follows always."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._following: dict[int, bool] = {}
        self._checkboxes: dict[int, viser.GuiCheckboxHandle] = {}

    def add_client(self, client: viser.ClientHandle, follow: bool = False, *, toggle: bool = True) -> None:
        """Track ``client``, initially ``follow``; ``toggle`` gives it its own checkbox."""
        if toggle:
            checkbox = client.gui.add_checkbox(
                FOLLOW_LABEL, follow, hint="view the cell as the operator's video monitor does"
            )

            @checkbox.on_update
            def _(event: viser.GuiEvent) -> None:
                self.set(client.client_id, bool(checkbox.value))

            with self._lock:
                self._checkboxes[client.client_id] = checkbox
        with self._lock:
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
            checkbox.value = follow  # type: ignore[misc]  # viser: the setter is the subclass's
        return changed

    def following(self) -> builtins.set[int]:  # builtins: this class has a method `set`
        """Ids of the clients that look through the camera."""
        with self._lock:
            return {cid for cid, on in self._following.items() if on}
