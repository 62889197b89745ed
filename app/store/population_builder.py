"""The population builder: keeps each tool's population memory fitted to the stored ones.

A thread of the web service (never the control loop's process): every
``LCP_POPULATION_REBUILD_S`` it reads, per tool, which memories teach the population
(:meth:`~app.store.repository.Repository.population_sources`: a network, an operator not
excluded by an admin) and at which revisions; when that list differs from the one the
newest population revision was built from, it fits a new one
(:func:`~app.learning.population_prior.build_population_prior`, from each memory's
networks and the places of its correction log) and stores it as the next revision.
Several services on one database may race for a revision: the unique (tool, revision)
lets one win, and the other's next turn finds the list unchanged.

A stored memory that cannot be decoded is left out with a log line; the build is bounded
(at most :data:`MAX_OPERATORS` memories of :data:`MAX_SITES_PER_OPERATOR` places each, and
the population networks' unit cap), so one turn takes milliseconds to a second.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Mapping
from datetime import UTC, datetime
from typing import Any

import numpy as np

from app.learning import MRANError
from app.learning.population_prior import DEFAULT_MAX_SITES, OperatorField, build_population_prior
from app.learning.preference_networks import PreferenceNetworks
from app.store.repository import PopulationRecord, Repository, StoreError

log = logging.getLogger(__name__)
MAX_OPERATORS = 200  # memories of one tool read for one build (the most revised first)
MAX_SITES_PER_OPERATOR = 500  # newest correction places of one memory


class PopulationBuilder:
    """Rebuilds the tools' population memories when the stored memories change."""

    def __init__(
        self,
        repository: Repository,
        tools: list[str],
        params: Mapping[str, Any],
        preset: str | None,
        *,
        max_units: int | None = None,
        interval_s: float = 30.0,
    ) -> None:
        """``params``: the memories' M-RAN parameters (their preset's, with the settings'
        overrides); ``max_units``: the memories' unit cap (the population keeps at most
        :data:`~app.learning.population_prior.DEFAULT_MAX_SITES` below it)."""
        self.repository = repository
        self.tools = list(tools)
        self.params = dict(params)
        self.preset = preset
        self.max_units = DEFAULT_MAX_SITES if max_units is None else min(max_units, DEFAULT_MAX_SITES)
        self.interval_s = interval_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def rebuild(self, tool: str, *, force: bool = False) -> PopulationRecord | None:
        """Build and store the next population revision of ``tool`` if its sources
        changed (or ``force``); the stored record, or None when nothing was written."""
        sources = self.repository.population_sources(tool)
        latest = self.repository.population(tool)
        if not force and (sources == (latest.sources if latest else [])):
            return None
        chosen = sorted(sources, key=lambda source: -source[1])[:MAX_OPERATORS]
        fields = []
        for operator, _ in chosen:
            record = self.repository.memory(operator, tool)
            if record is None or not record.state:
                continue
            try:
                networks = PreferenceNetworks.from_state(record.state)
            except MRANError as error:
                log.error(
                    "the memory of %r for %r (revision %d) is unusable and left out of the population: %s",
                    operator,
                    tool,
                    record.revision,
                    error,
                )
                continue
            sites = self.repository.correction_sites(operator, tool, MAX_SITES_PER_OPERATOR)
            fields.append(OperatorField(networks, np.asarray(sites, dtype=float).reshape(-1, 3)))
        prior = build_population_prior(fields, self.params, max_units=self.max_units)
        built = PopulationRecord(
            tool,
            (latest.revision if latest else 0) + 1,
            prior.operators,
            prior.networks.n_units,
            prior.networks.zoom.params(),
            prior.networks.to_state(),
            self.preset,
            sources,
            datetime.now(UTC),
        )
        if not self.repository.save_population(built):
            return None  # another service stored this revision first
        log.info(
            "population memory of %s: revision %d from %d operators, %d units",
            tool,
            built.revision,
            built.operators,
            built.units,
        )
        return built

    def rebuild_all(self) -> list[PopulationRecord]:
        """One turn over every tool; a tool whose build fails is logged and skipped."""
        stored = []
        for tool in self.tools:
            try:
                record = self.rebuild(tool)
            except (StoreError, MRANError) as error:
                log.error("could not rebuild the population memory of %s: %s", tool, error)
                continue
            except Exception:  # the database is down: the next turn tries again
                log.exception("could not rebuild the population memory of %s", tool)
                continue
            if record is not None:
                stored.append(record)
        return stored

    def start(self) -> None:
        """Rebuild now and then every ``interval_s``, in a daemon thread."""
        self._thread = threading.Thread(target=self._run, name="population-builder", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop after the current turn (waits at most 5 s)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while not self._stop.is_set():
            self.rebuild_all()
            self._stop.wait(self.interval_s)
