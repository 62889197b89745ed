"""The long-lived parts of the running service, built in the FastAPI lifespan."""

from __future__ import annotations

import logging
from dataclasses import dataclass

from app.control import CameraControlParameters, CellController, simulated_drivers
from app.kinematics import CellModel, load_cell_description
from app.learning import PreferenceMemory
from app.learning.presets import preset_parameters
from app.loop.control_loop import ControlLoop
from app.loop.learning_camera import LearningCamera, ZoomParameters
from app.loop.safety import SafetySupervisor
from app.settings import Settings

log = logging.getLogger(__name__)


@dataclass
class Service:
    """The cell, the memory and the control loop of one running service."""

    settings: Settings
    cell: CellModel
    memory: PreferenceMemory
    loop: ControlLoop

    @classmethod
    def build(cls, settings: Settings) -> Service:
        """Load the cell, make the memory and the loop (not started)."""
        cell = CellModel(load_cell_description(settings.cell_file))
        period = 1.0 / settings.control_rate_hz
        fr, gr = simulated_drivers(cell, period)
        controller = CellController(
            cell, fr, gr, period, CameraControlParameters(target_point=settings.target_point)
        )
        params = {**preset_parameters(settings.mran_preset), **settings.mran_params}
        memory = PreferenceMemory(3, params)
        zoom = ZoomParameters(
            nominal=settings.nominal_zoom_m,
            minimum=settings.zoom_min_m,
            maximum=settings.zoom_max_m,
            max_change=settings.max_change_m,
            err_threshold=settings.err_threshold_m,
            train_every=settings.train_every,
        )
        camera = LearningCamera(controller, memory, zoom)
        supervisor = SafetySupervisor(
            settings.input_timeout_ms / 1000.0, settings.deadline_misses_halt
        )
        cell.description.tool(settings.default_tool)  # refuse an unknown tool at start
        loop = ControlLoop(
            camera, supervisor, settings.control_rate_hz, settings.default_operator,
            settings.default_tool,
        )
        return cls(settings, cell, memory, loop)

    def start(self) -> None:
        """Start the control loop."""
        self.loop.start()
        log.info("control loop running at %.0f Hz", self.settings.control_rate_hz)

    def stop(self) -> None:
        """Halt and stop the control loop."""
        self.loop.estop("service stopping")
        self.loop.stop()
