"""Who a browser of the scene is: the logged-in operator behind one viser client."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

SceneView = Literal["cell", "camera"]


@dataclass(frozen=True)
class SceneViewer:
    """The operator a viser client belongs to, as the relay vouches for it.

    Attributes:
        name: the operator's name.
        admin: whether the operator is an admin (only admins may look at another
            operator's learned field).
        view: ``"cell"`` for the overview with its own GUI, ``"camera"`` for the clean
            view through the FR camera (no GUI, no field overlay).
    """

    name: str
    admin: bool
    view: SceneView = "cell"
