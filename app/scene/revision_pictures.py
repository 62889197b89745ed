"""Pictures of a memory computed once per (key, revision) and shared by the browsers.

Both learned fields (the zoom field, :mod:`app.scene.field_layer`, and the viewpoint
field, :mod:`app.scene.viewpoint_layer`) redraw a browser only when the revision it
shows changes, at most every ``interval_s``, and reuse a picture another browser of the
same key and revision already has.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, Protocol, TypeVar

PICTURES_KEPT = 8  # computed pictures kept for other browsers that show the same one


class Picture(Protocol):
    """What a picture must say: whose memory and which revision it shows."""

    @property
    def key(self) -> Hashable:
        """Whose memory it shows."""
        ...

    @property
    def revision(self) -> int:
        """Which revision of it."""
        ...


P = TypeVar("P", bound=Picture)


def redraw_due(
    current: Picture | None, key: Hashable, revision: int, drawn_at: float, now: float, interval_s: float
) -> bool:
    """Whether a browser that shows ``current`` (drawn at ``drawn_at`` [s]) is to be
    redrawn with ``key`` at ``revision``: it shows something else, and its last redraw
    is at least ``interval_s`` old."""
    if current is not None and (current.key, current.revision) == (key, revision):
        return False
    return now - drawn_at >= interval_s


class RevisionPictures(Generic[P]):
    """The newest :data:`PICTURES_KEPT` pictures, by (key, revision)."""

    def __init__(self, kept: int = PICTURES_KEPT) -> None:
        self.kept = kept
        self._pictures: OrderedDict[tuple[Hashable, int], P] = OrderedDict()

    def get(self, key: Hashable, revision: int, compute: Callable[[], P]) -> tuple[P, bool]:
        """The picture of ``key`` at ``revision``, and whether it was computed now
        (``compute()`` is called only when no browser has it yet)."""
        picture = self._pictures.get((key, revision))
        if picture is not None:
            return picture, False
        picture = compute()
        self._pictures[(key, revision)] = picture
        while len(self._pictures) > self.kept:
            self._pictures.popitem(last=False)
        return picture, True
