"""The long-lived parts of the running service, built in the FastAPI lifespan."""

from __future__ import annotations

import logging
import secrets
from dataclasses import dataclass, field
from datetime import timedelta

from app.accounts.login_limiter import LoginLimiter
from app.accounts.passwords import hash_password
from app.accounts.tokens import new_token
from app.kinematics import CellModel, load_cell_description
from app.kinematics.camera_calibration import CALIBRATION_FILE, CameraCalibration, load_camera_calibration
from app.learning.presets import preset_parameters
from app.runtime.control_core import build_control_core
from app.runtime.control_port import ControlPort
from app.runtime.local_control import LocalControl
from app.runtime.process_control import ProcessControl
from app.settings import Settings
from app.store.database import make_engine, upgrade
from app.store.population_builder import PopulationBuilder
from app.store.repository import Repository

log = logging.getLogger(__name__)
LOGIN_LINK_LIFETIME = timedelta(hours=1)


@dataclass
class Service:
    """The cell, the store and the control core of one running service.

    ``control`` is the one boundary to the control core (:mod:`app.runtime.control_port`):
    in a process of its own by default, in this process with ``LCP_CONTROL_PROCESS=false``.
    The memories are read where they live, in ``repository``.
    """

    settings: Settings
    cell: CellModel
    repository: Repository
    control: ControlPort
    population: PopulationBuilder
    camera: CameraCalibration  # the camera platform's camera (robots/camera_info.yaml)
    login_limiter: LoginLimiter = field(default_factory=LoginLimiter)
    login_link: str | None = None  # printed once when the first admin was created
    admin_created: bool = False  # this start created the first admin

    @classmethod
    def build(cls, settings: Settings) -> Service:
        """Migrate the database, load the cell, make the first admin and the control core.

        Nothing runs yet: :meth:`start` starts the core (its process, or its threads).
        """
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        url = settings.resolved_database_url
        upgrade(url)
        repository = Repository(make_engine(url))
        cell = CellModel(load_cell_description(settings.cell_file))
        cell.description.tool(settings.default_tool)  # refuse an unknown tool at start
        camera = load_camera_calibration(
            settings.camera_calibration or cell.description.root / CALIBRATION_FILE.name
        )
        repository.sync_tools((t.name, t.label) for t in cell.description.tools.values())
        admin_created, login_link = _ensure_admin(settings, repository)
        control: ControlPort
        if settings.control_process:
            control = ProcessControl(settings)
        else:
            control = LocalControl(build_control_core(settings, repository, cell))
        population = PopulationBuilder(
            repository,
            list(cell.description.tools),
            {**preset_parameters(settings.mran_preset), **settings.mran_params},
            settings.mran_preset,
            max_units=settings.max_memory_units,
            interval_s=settings.population_rebuild_s,
        )
        return cls(
            settings,
            cell,
            repository,
            control,
            population,
            camera,
            login_link=login_link,
            admin_created=admin_created,
        )

    def start(self) -> None:
        """Start the control core; say how to log in when this start made the first admin."""
        self.control.start()
        self.population.start()
        where = "its own process" if self.settings.control_process else "a thread"
        log.info("control loop running at %.0f Hz in %s", self.settings.control_rate_hz, where)
        if self.login_link:
            print(
                "\n  First start: an account 'admin' was created. Log in once with this link\n"
                f"  (valid for one use, within an hour):\n\n    {self.login_link}\n",
                flush=True,
            )
        elif self.admin_created:
            print(
                "\n  First start: an account 'admin' was created with the password of LCP_ADMIN_PASSWORD.\n",
                flush=True,
            )

    def stop(self) -> None:
        """Halt, stop the loop, commit what is pending, stop the memory sync; then stop the
        population builder."""
        self.control.stop()
        self.population.stop()


def _ensure_admin(settings: Settings, repository: Repository) -> tuple[bool, str | None]:
    """On first start, create ``admin``: with the password from the settings, or with a
    random one that nobody knows and a one-time login link (as Jupyter prints one).
    Returns whether it was created, and the link if one was made."""
    if repository.count_operators() > 0:
        return False, None
    given = settings.admin_password
    password = given.get_secret_value() if given else secrets.token_urlsafe(18)
    repository.create_operator("admin", hash_password(password), "admin")
    if given:
        return True, None
    token = new_token()
    repository.create_login_link("admin", token, LOGIN_LINK_LIFETIME)
    return True, f"http://{settings.host}:{settings.port}/api/login/link?token={token}"
