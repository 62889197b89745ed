"""The memories compared in the operator study, all behind Algorithm 1's calc and train.

Every learner answers ``calc(operator, tool, p)`` (the zoom offset [m] from nominal) and
``train(operator, tool, p, err)`` (move toward calc + err), so the same
:class:`~app.loop.learning_camera.LearningCamera` runs over each; ``start_visit`` is
called when the GR arrives somewhere new.

- :class:`~app.learning.PreferenceMemory`: the paper's table (operator, tool) → M-RAN
  (Fig. 4), in either EKF mode and with any parameter preset.
- :class:`SharedMemory`: one M-RAN for every operator and tool (no table of Fig. 4).
- :class:`KNNMemory`: the table with river's ``KNNRegressor`` (k = 5, every sample
  kept) instead of M-RAN: the target calc(p) + err is stored as a sample.
- :class:`NoLearning`: the plain active camera control, a fixed nominal zoom. The
  operator's joystick still moves the zoom (desiredDist = zoomDist + j·maxChange, held
  while the GR stays), as in the original controller where "the operator is allowed
  to vary a desired zoom distance on-line" (section 2.3), but nothing is kept when the
  GR moves on.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

from river import neighbors

from app.learning import PreferenceMemory
from app.learning.presets import preset_parameters

SHARED_KEY = ("everyone", "every-tool")


class Memory(Protocol):
    """What Algorithm 1 needs of a memory, plus the study's arrival hook."""

    def calc(self, operator: str, tool: str, p: Sequence[float]) -> float:
        """The zoom offset at p [m]."""
        ...

    def calc_viewpoint(self, operator: str, tool: str, p: Sequence[float]) -> tuple[float, float]:
        """The learned viewpoint offsets [rad] at p [m]."""
        ...

    def train(
        self,
        operator: str,
        tool: str,
        p: Sequence[float],
        err: float | None,
        *,
        azimuth: float | None = None,
        elevation: float | None = None,
    ) -> None:
        """Move the offset at p toward calc(p) + err [m]."""
        ...

    def start_visit(self) -> None:
        """The GR has arrived at a new place."""
        ...


class TableMemory(PreferenceMemory):
    """The paper's memory, (operator, tool) → M-RAN, with a no-op arrival hook."""

    def start_visit(self) -> None:
        """Nothing to do: the memory keeps everything."""


class SharedMemory:
    """One M-RAN network for every operator and tool."""

    def __init__(self, params: Mapping[str, Any]) -> None:
        self.memory = PreferenceMemory(3, params)

    def calc(self, operator: str, tool: str, p: Sequence[float]) -> float:
        """The shared network's offset at p [m], whoever asks."""
        return self.memory.calc(*SHARED_KEY, p)

    def calc_viewpoint(self, operator: str, tool: str, p: Sequence[float]) -> tuple[float, float]:
        """The shared networks' viewpoint offsets at p [rad], whoever asks."""
        return self.memory.calc_viewpoint(*SHARED_KEY, p)

    def train(
        self,
        operator: str,
        tool: str,
        p: Sequence[float],
        err: float | None,
        *,
        azimuth: float | None = None,
        elevation: float | None = None,
    ) -> None:
        """Train the shared networks."""
        self.memory.train(*SHARED_KEY, p, err, azimuth=azimuth, elevation=elevation)

    def start_visit(self) -> None:
        """Nothing to do."""


class KNNMemory:
    """The (operator, tool) table with river's k-NN regressor as each entry."""

    def __init__(self, n_neighbors: int = 5, window: int = 1_000_000) -> None:
        self.n_neighbors = n_neighbors
        self.window = window  # samples kept per entry: all of them, as a table memory would
        self._models: dict[tuple[str, str, str], Any] = {}  # (operator, tool, output)
        self._cache: dict[str, tuple[tuple[str, str, tuple[float, ...]], float]] = {}

    def _calc(self, operator: str, tool: str, p: Sequence[float], output: str) -> float:
        key = (operator, tool, tuple(float(v) for v in p))
        cached = self._cache.get(output)
        if cached is not None and cached[0] == key:  # the GR is still: same answer
            return cached[1]
        model = self._models.get((operator, tool, output))
        value = 0.0 if model is None else float(model.predict_one(dict(enumerate(key[2]))))
        self._cache[output] = (key, value)
        return value

    def calc(self, operator: str, tool: str, p: Sequence[float]) -> float:
        """The mean of the k nearest stored targets; 0 before the entry's first sample."""
        return self._calc(operator, tool, p, "zoom")

    def calc_viewpoint(self, operator: str, tool: str, p: Sequence[float]) -> tuple[float, float]:
        """The viewpoint offsets [rad]: the same k-NN, one per angle."""
        return self._calc(operator, tool, p, "azimuth"), self._calc(operator, tool, p, "elevation")

    def train(
        self,
        operator: str,
        tool: str,
        p: Sequence[float],
        err: float | None,
        *,
        azimuth: float | None = None,
        elevation: float | None = None,
    ) -> None:
        """Store the sample (p, calc(p) + err) of each output given."""
        for output, error in (("zoom", err), ("azimuth", azimuth), ("elevation", elevation)):
            if error is None:
                continue
            target = self._calc(operator, tool, p, output) + error
            model = self._models.get((operator, tool, output))
            if model is None:
                engine = neighbors.LazySearch(window_size=self.window)
                model = self._models[(operator, tool, output)] = neighbors.KNNRegressor(
                    n_neighbors=self.n_neighbors, engine=engine
                )
            model.learn_one(dict(enumerate(float(v) for v in p)), target)
            self._cache.pop(output, None)

    def start_visit(self) -> None:
        """Nothing to do."""


class NoLearning:
    """A fixed nominal zoom; the operator's adjustment lasts only while the GR stays."""

    def __init__(self) -> None:
        self.offset = 0.0  # [m] the operator's adjustment at the current place
        self.view = (0.0, 0.0)  # [rad] and of the viewpoint

    def calc(self, operator: str, tool: str, p: Sequence[float]) -> float:
        """The current adjustment, wherever the GR is."""
        return self.offset

    def calc_viewpoint(self, operator: str, tool: str, p: Sequence[float]) -> tuple[float, float]:
        """The current viewpoint adjustment [rad], wherever the GR is."""
        return self.view

    def train(
        self,
        operator: str,
        tool: str,
        p: Sequence[float],
        err: float | None,
        *,
        azimuth: float | None = None,
        elevation: float | None = None,
    ) -> None:
        """The joystick moves the zoom and the viewpoint directly."""
        self.offset += err or 0.0
        self.view = (self.view[0] + (azimuth or 0.0), self.view[1] + (elevation or 0.0))

    def start_visit(self) -> None:
        """The GR moved on: back to the nominal zoom and view."""
        self.offset, self.view = 0.0, (0.0, 0.0)


def learner_factories(presets: Sequence[str]) -> dict[str, Callable[[], Memory]]:
    """The study's learners by name: M-RAN (both EKF modes) and shared M-RAN per preset,
    then the k-NN table and no learning."""
    factories: dict[str, Callable[[], Memory]] = {}
    for preset in presets:
        params = preset_parameters(preset)
        for mode in ("local", "global"):
            mode_params = {**params, "ekf": mode}
            factories[f"M-RAN {mode} [{preset}]"] = functools.partial(TableMemory, 3, mode_params)
        factories[f"shared M-RAN [{preset}]"] = functools.partial(SharedMemory, params)
    factories["k-NN table (river)"] = KNNMemory
    factories["no learning"] = NoLearning
    return factories
