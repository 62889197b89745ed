"""Which CPUs the web server's process may use while the control process has one of its own."""

from __future__ import annotations

import logging

from app.scheduling.cpu_affinity import AffinityError, pin_process, usable_cpus

log = logging.getLogger(__name__)


class WebProcessCpus:
    """Keeps this process's threads off the control loop's CPU, and gives them back."""

    def __init__(self) -> None:
        self._own: set[int] | None = None  # this process's CPUs before keeping off one

    def keep_off(self, cpu: int | None) -> None:
        """Move this process's threads to the CPUs other than ``cpu`` (None: leave them),
        so that the web server never takes the control loop's core; a machine with one
        CPU shares it, with a warning."""
        if cpu is None or self._own is not None:  # none asked, or kept off already
            return
        try:
            own = usable_cpus()
            others = own - {cpu}
            if not others:
                log.warning("CPU %d is this machine's only CPU: the web server shares it", cpu)
                return
            self._own = own  # restored by release, also after a partial failure
            pin_process(others)
        except AffinityError as error:
            log.warning("could not keep the web server off CPU %d: %s", cpu, error)
            return
        log.info("control process on CPU %d; the web server on CPUs %s", cpu, sorted(others))

    def release(self) -> None:
        """Give this process back the CPUs it had before :meth:`keep_off`."""
        if self._own is not None:
            try:
                pin_process(self._own)
            except AffinityError as error:
                log.warning("could not restore this process's CPUs: %s", error)
            self._own = None
