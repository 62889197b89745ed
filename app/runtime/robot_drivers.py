"""The two robots' drivers, as the settings choose them: simulated, or real over KUKA RSI."""

from __future__ import annotations

import logging
import os
import threading
from typing import Any

import numpy as np

from app.control import RobotDriver
from app.drivers.rsi import build_rsi_driver
from app.drivers.rsi_process import RsiAffinityError, RsiDriverProcess, build_rsi_driver_process
from app.drivers.simulated_servo import simulated_drivers
from app.kinematics import CellModel
from app.settings import Settings

log = logging.getLogger(__name__)


def rsi_cpus(settings: Settings) -> set[int] | None:
    """The CPUs of the RSI answering processes (None: those of the control process).

    ``rsi_cpu`` set: that CPU alone. Else, with ``control_cpu`` set: every CPU but the
    loop's, where they only meet the web server, never the loop's step (whose own CPU they
    would otherwise inherit); the kernel keeps the ones this machine's cpuset allows. A
    machine with one CPU shares it. Neither set: unpinned, like the control process.
    """
    if settings.rsi_cpu is not None:
        return {settings.rsi_cpu}
    if settings.control_cpu is None:
        return None
    others = set(range(os.cpu_count() or 1)) - {settings.control_cpu}
    return others or None


def _driver_process(
    settings: Settings, cell: CellModel, robot: str, port: int, **options: Any
) -> RsiDriverProcess:
    """``robot``'s driver process on :func:`rsi_cpus`; if the machine refuses the default
    CPUs, next to the loop with a warning (an ``rsi_cpu`` refused is an error)."""
    cpus = rsi_cpus(settings)
    try:
        driver = build_rsi_driver_process(cell, robot, settings.rsi_host, port, cpus=cpus, **options)
    except RsiAffinityError as error:
        if settings.rsi_cpu is not None:
            raise
        log.warning("%s; it shares the control process's CPUs", error)
        cpus = None
        driver = build_rsi_driver_process(cell, robot, settings.rsi_host, port, cpus=None, **options)
    log.info("%s: RSI answers on CPUs %s", robot.upper(), "any" if cpus is None else sorted(cpus))
    return driver


def make_drivers(
    settings: Settings, cell: CellModel, period: float, resume: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[RobotDriver, RobotDriver]:
    """The FR's and the GR's drivers; each real one is answering its robot already.

    ``period`` [s] is the control loop's; ``resume``: where the simulated FR and GR start
    (their start poses if None). A real robot is waited for at most
    ``rsi_connect_timeout_s`` (both at once); one that has not sent its first packet by
    then is logged with what to check, and its driver's fault keeps the loop halted
    until it does.
    """
    fr, gr = simulated_drivers(cell, period, resume)
    drivers: dict[str, RobotDriver] = {"fr": fr, "gr": gr}
    for robot, choice, port, robot_host in (
        ("fr", settings.fr_driver, settings.fr_rsi_port, settings.fr_rsi_robot_host),
        ("gr", settings.gr_driver, settings.gr_rsi_port, settings.gr_rsi_robot_host),
    ):
        if choice != "rsi":
            continue
        options: dict[str, Any] = dict(
            sen_type=settings.rsi_sen_type,
            cycle_s=settings.rsi_cycle_ms / 1000.0,
            robot_host=robot_host,
            link_timeout_s=settings.rsi_link_timeout_ms / 1000.0,
            speed_scale=settings.rsi_speed_scale,
            rsi_timeout=settings.rsi_timeout,
        )
        if settings.rsi_answer == "process":
            drivers[robot] = _driver_process(
                settings,
                cell,
                robot,
                port,
                realtime_priority=settings.rsi_realtime_priority,
                **options,
            )
        else:
            drivers[robot] = build_rsi_driver(cell, robot, settings.rsi_host, port, **options).start()
        log.info("%s: KUKA RSI on %s:%d (%s)", robot.upper(), settings.rsi_host, port, settings.rsi_answer)
    _wait_for_robots(list(drivers.values()), settings.rsi_connect_timeout_s)
    return drivers["fr"], drivers["gr"]


def _wait_for_robots(drivers: list[RobotDriver], timeout: float) -> None:
    """Wait for every robot at once (a simulated one is ready at once); log the ones that
    did not come."""

    def wait(driver: RobotDriver) -> None:
        problem = driver.wait_ready(timeout)
        if problem is not None:
            log.error("%s", problem)

    waiters = [threading.Thread(target=wait, args=(d,), daemon=True) for d in drivers]
    for waiter in waiters:
        waiter.start()
    for waiter in waiters:
        waiter.join()


def close_drivers(*drivers: RobotDriver) -> None:
    """Stop the robots cleanly, all at once (a real one ramps to standstill and answers RSI's
    Stop), then release their links; a robot that cannot be told in time stops RSI by its
    Timeout."""
    results: dict[str, bool] = {}

    def close(driver: RobotDriver) -> None:
        name = _name(driver)
        results[name] = driver.close()

    closers = [threading.Thread(target=close, args=(d,), daemon=True) for d in drivers]
    for closer in closers:
        closer.start()
    for closer in closers:
        closer.join(5.0)
    for name, stopped in sorted(results.items()):
        if name.startswith("sim"):
            continue
        if stopped:
            log.info("%s: RSI stopped cleanly (ramped to standstill, Stop answered)", name)
        else:
            log.warning("%s: no RSI session to stop cleanly; the controller stops RSI by its Timeout", name)


def _name(driver: RobotDriver) -> str:
    """The robot's name in the log: the RSI link's robot (FR, GR), or "sim" for a simulated one."""
    status = driver.link_status()
    return str(status.get("robot", "sim")).upper() if status.get("driver") == "rsi" else "sim"
