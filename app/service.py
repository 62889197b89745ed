"""The long-lived parts of the running service, built in the FastAPI lifespan."""

from __future__ import annotations

import logging
import secrets
from dataclasses import dataclass, field
from datetime import timedelta

from app.accounts.login_limiter import LoginLimiter
from app.accounts.passwords import hash_password
from app.accounts.tokens import new_token
from app.control import CameraControlParameters, CellController, simulated_drivers
from app.kinematics import CellModel, load_cell_description
from app.learning import PreferenceMemory
from app.learning.presets import preset_parameters
from app.loop.control_loop import ControlLoop
from app.loop.correction_recorder import CorrectionRecorder
from app.loop.learning_camera import LearningCamera, ZoomParameters
from app.loop.safety import SafetySupervisor
from app.settings import Settings
from app.store.database import make_engine, upgrade
from app.store.memory_writer import MemoryWriter
from app.store.repository import Repository

log = logging.getLogger(__name__)
LOGIN_LINK_LIFETIME = timedelta(hours=1)


@dataclass
class Service:
    """The cell, the memory, the store and the control loop of one running service."""

    settings: Settings
    cell: CellModel
    memory: PreferenceMemory
    loop: ControlLoop
    repository: Repository
    writer: MemoryWriter
    login_limiter: LoginLimiter = field(default_factory=LoginLimiter)
    login_link: str | None = None  # printed once when the first admin was created

    @classmethod
    def build(cls, settings: Settings) -> Service:
        """Migrate the database, load the cell and the memories, make the loop (not started)."""
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        url = settings.resolved_database_url
        upgrade(url)
        repository = Repository(make_engine(url))
        cell = CellModel(load_cell_description(settings.cell_file))
        cell.description.tool(settings.default_tool)  # refuse an unknown tool at start
        repository.sync_tools((t.name, t.label) for t in cell.description.tools.values())

        params = {**preset_parameters(settings.mran_preset), **settings.mran_params}
        memory = PreferenceMemory(3, params)
        writer = MemoryWriter(repository, memory, settings.mran_preset)
        for record in repository.memories():
            memory.load(record.operator, record.tool, record.state, revision=record.revision)
            writer.set_committed(record.operator, record.tool, record.revision)

        period = 1.0 / settings.control_rate_hz
        fr, gr = simulated_drivers(cell, period)
        controller = CellController(
            cell, fr, gr, period, CameraControlParameters(target_point=settings.target_point)
        )
        zoom = ZoomParameters(
            nominal=settings.nominal_zoom_m,
            minimum=settings.zoom_min_m,
            maximum=settings.zoom_max_m,
            max_change=settings.max_change_m,
            err_threshold=settings.err_threshold_m,
            train_every=settings.train_every,
        )
        supervisor = SafetySupervisor(
            settings.input_timeout_ms / 1000.0, settings.deadline_misses_halt
        )
        first_operator = repository.operators()
        loop = ControlLoop(
            LearningCamera(controller, memory, zoom), supervisor, settings.control_rate_hz,
            first_operator[0].name if first_operator else "admin", settings.default_tool,
            recorder=CorrectionRecorder(writer.requests),
        )
        service = cls(settings, cell, memory, loop, repository, writer)
        service._ensure_admin()
        return service

    def _ensure_admin(self) -> None:
        """On first start, create ``admin``: with the password from the settings, or with a
        random one that nobody knows and a one-time login link (as Jupyter prints one)."""
        if self.repository.count_operators() > 0:
            return
        given = self.settings.admin_password
        password = given.get_secret_value() if given else secrets.token_urlsafe(18)
        self.repository.create_operator("admin", hash_password(password), "admin")
        if given:
            return
        token = new_token()
        self.repository.create_session("admin", token, LOGIN_LINK_LIFETIME, one_time=True)
        host, port = self.settings.host, self.settings.port
        self.login_link = f"http://{host}:{port}/api/login/link?token={token}"

    def start(self) -> None:
        """Start the writer and the control loop; print the first admin's login link."""
        self.writer.start()
        self.loop.start()
        log.info("control loop running at %.0f Hz", self.settings.control_rate_hz)
        if self.login_link:
            print(
                "\n  First start: an account 'admin' was created. Log in once with this link\n"
                f"  (valid for one use, within an hour):\n\n    {self.login_link}\n",
                flush=True,
            )

    def stop(self) -> None:
        """Halt, stop the loop, commit what is pending, stop the writer."""
        self.loop.estop("service stopping")
        self.loop.stop()
        if self.loop.recorder is not None:
            self.loop.recorder.flush()
        self.writer.stop()
