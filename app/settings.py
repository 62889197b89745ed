"""The service's settings, from ``LCP_*`` environment variables (pydantic-settings)."""

from __future__ import annotations

import ipaddress
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from app.video.source_spec import parse_source


class Settings(BaseSettings):
    """Every setting of ``learning-camera serve``; each reads ``LCP_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix="LCP_", extra="ignore")

    host: str = Field("127.0.0.1", description="address to listen on")
    port: int = Field(8000, ge=0, le=65535, description="port to listen on (0: any free one)")
    data_dir: Path = Field(Path("data"), description="folder for the database and results")
    cell_file: Path | None = Field(None, description="cell description (default robots/cell.toml)")
    camera_calibration: Path | None = Field(
        None,
        description="the camera's calibration, camera_info YAML (default camera_info.yaml by the cell file)",
    )
    control_rate_hz: float = Field(100.0, ge=10.0, le=250.0, description="control loop rate [Hz]")
    policy_rate_hz: float = Field(
        10.0, gt=0.0, le=250.0, description="Algorithm 1's correction (training) rate [Hz]"
    )
    nominal_zoom_m: float = Field(1.0, gt=0.0, description="zoom distance of an empty memory [m]")
    zoom_min_m: float = Field(0.4, gt=0.0, description="shortest commanded zoom distance [m]")
    zoom_max_m: float = Field(1.8, gt=0.0, description="longest commanded zoom distance [m]")
    max_change_m: float = Field(
        0.02, gt=0.0, description="maxChange: correction per policy tick at full deflection [m]"
    )
    err_threshold_m: float = Field(
        0.002, ge=0.0, description="errThreshold: smaller corrections are not learned [m]"
    )
    target_point: Literal["tool", "wrist", "flange"] = Field(
        "tool", description="GR point the camera follows (the paper: wrist)"
    )
    mran_preset: str = Field("product", description="named M-RAN parameter preset (app/learning/presets.py)")
    mran_params: dict[str, Any] = Field(
        default_factory=dict, description='M-RAN parameters over the preset, as JSON: {"kappa": 0.2}'
    )
    max_memory_units: int = Field(
        2000,
        ge=1,
        le=100_000,
        description="most units of one memory (operator x tool): imports above are refused "
        "and learning stops growing the network there",
    )
    warm_start: Literal["population", "empty"] = Field(
        "population",
        description="what a new operator's memory for a tool starts from: a copy of the "
        "tool's population memory (what the other operators taught) or nothing",
    )
    population_rebuild_s: float = Field(
        30.0,
        ge=1.0,
        le=86_400.0,
        description="how often the service looks for changed memories and rebuilds the "
        "tools' population memories [s]",
    )
    input_timeout_ms: float = Field(
        100.0,
        gt=0.0,
        le=1000.0,
        description="input older than this stops the robots: a hold, or a halt (see input_resume_ms) [ms]",
    )
    input_resume_ms: float = Field(
        500.0,
        ge=0.0,
        le=2000.0,
        description="late input that returns within this (after the input timeout), the deadman "
        "held, resumes motion without a re-press; a longer gap halts [ms] (0: every gap halts)",
    )
    deadline_misses_halt: int = Field(
        100, ge=1, description="consecutive late control ticks that halt the robots"
    )
    state_rate_hz: float = Field(
        50.0, ge=30.0, le=250.0, description="websocket state rate of the operator in control [Hz]"
    )
    observer_state_rate_hz: float = Field(
        10.0,
        ge=1.0,
        le=250.0,
        description="websocket state rate of observing connections [Hz] (at most the state rate)",
    )
    recording: bool = Field(
        True, description="record every control session to an MCAP file (off: record nothing)"
    )
    recordings_dir: Path | None = Field(
        None, description="folder of the session recordings (default: <data_dir>/recordings)"
    )
    recordings_max_gb: float = Field(
        10.0, gt=0.0, description="the recordings' folder is kept under this size [GB]; the oldest go first"
    )
    recordings_max_days: float | None = Field(
        None, gt=0.0, description="recordings older than this are deleted [days] (unset: kept)"
    )
    header_timeout_s: float = Field(
        10.0,
        gt=0.0,
        le=300.0,
        description="a request's headers must arrive within this [s] of the connection (or of "
        "the previous response); a slower client gets 408 and is disconnected",
    )
    max_sockets_per_operator: int = Field(
        5,
        ge=1,
        le=1000,
        description="console websockets one account may have open at once; one more is closed with code 4429",
    )
    max_message_bytes: int = Field(
        4096, ge=256, le=1_048_576, description="largest websocket message accepted [bytes]"
    )
    control_process: bool = Field(
        True,
        description="run the loop, the memories and their writer in a process of their own "
        "(false: in a thread of the web server, sharing its GIL)",
    )
    control_realtime_priority: int = Field(
        0,
        ge=0,
        le=99,
        description="SCHED_FIFO priority of the control thread, 1-99 (0: normal scheduling; "
        "needs CAP_SYS_NICE)",
    )
    control_wait: Literal["sleep", "spin"] = Field(
        "sleep",
        description="how the control thread waits between ticks: sleep, or spin (busy-wait, "
        "yielding the CPU, on the control_cpu: a core that never idles keeps its caches, at "
        "the cost of that whole core)",
    )
    control_cpu: int | None = Field(
        None,
        ge=0,
        description="pin the control process to this CPU and keep the web server off it "
        "(with the kernel's isolcpus=, a core of its own)",
    )
    fr_driver: Literal["sim", "rsi"] = Field(
        "sim", description="the FR: simulated, or a real KR 16 over KUKA RSI (robots/krl/)"
    )
    gr_driver: Literal["sim", "rsi"] = Field(
        "sim", description="the GR and its gantry: simulated, or real over KUKA RSI"
    )
    rsi_host: str = Field("0.0.0.0", description="address the RSI drivers bind (the robot LAN's)")
    fr_rsi_port: int = Field(49152, ge=1, le=65535, description="UDP port of the FR's RSI link")
    gr_rsi_port: int = Field(49153, ge=1, le=65535, description="UDP port of the GR's RSI link")
    fr_rsi_robot_host: str | None = Field(
        None,
        description="the FR controller's address: only it may start an RSI session "
        "(unset: the first controller to send; set it on a shared robot LAN)",
    )
    gr_rsi_robot_host: str | None = Field(
        None,
        description="the GR controller's address: only it may start an RSI session",
    )
    rsi_sen_type: str = Field(
        "ImFree",
        pattern=r"^[A-Za-z0-9_]{1,32}$",
        description="SENTYPE of the controllers' RSI Ethernet config (the answers' Type)",
    )
    rsi_cycle_ms: int = Field(4, description="the robots' RSI cycle: 4 (#IPO_FAST) or 12 (#IPO) ms")
    rsi_answer: Literal["process", "thread"] = Field(
        "process",
        description="where the RSI answers are made: a process of their own per robot (keeps "
        "the cycle's deadline; see docs/rsi.md), or a thread of the control process",
    )
    rsi_realtime_priority: int = Field(
        0,
        ge=0,
        le=99,
        description="SCHED_FIFO priority of the RSI answering processes (0: normal; needs "
        "CAP_SYS_NICE; put it above LCP_CONTROL_REALTIME_PRIORITY)",
    )
    rsi_cpu: int | None = Field(
        None,
        ge=0,
        description="pin the RSI answering processes to this CPU (unset: every CPU but "
        "control_cpu's, so that they never queue behind the loop; docs/rsi.md)",
    )
    rsi_link_timeout_ms: float = Field(
        100.0,
        ge=20.0,
        le=1000.0,
        description="a robot silent this long loses its RSI link: the loop halts [ms]",
    )
    rsi_speed_scale: float = Field(
        1.0,
        gt=0.0,
        le=1.0,
        description="scale of the RSI setpoints' velocity limits (the data sheet's): e.g. 0.1 "
        "for commissioning in T1; acceleration and jerk limits are robots/cell.toml's",
    )
    rsi_timeout: int = Field(
        100,
        ge=1,
        le=100000,
        description="the Timeout of the controllers' RSI Ethernet object (late answers before "
        "RSI stops): a link quiet longer than that many cycles takes any packet as a new session",
    )
    rsi_connect_timeout_s: float = Field(
        5.0,
        gt=0.0,
        le=60.0,
        description="how long the start waits for each robot's first RSI packet [s]",
    )
    default_tool: str = Field("laser_vibrometer", description="tool mounted at start")
    database_url: str | None = Field(
        None, description="SQLAlchemy URL (default: SQLite file learning-camera.sqlite3 in data_dir)"
    )
    admin_password: SecretStr | None = Field(
        None, description="password of the first admin (default: random, with a login link)"
    )
    allowed_origins: list[str] = Field(
        default_factory=list, description='extra websocket origins, JSON: ["https://console.plant"]'
    )
    trusted_proxies: list[str] = Field(
        default_factory=list,
        description='reverse proxies whose X-Forwarded-For names the client, JSON: ["10.0.0.5"] '
        "(addresses or networks; empty: the header is never believed)",
    )
    camera_source: str = Field(
        "none",
        max_length=2000,
        description="the camera platform's camera: none (the console shows the rendered view), a "
        "V4L2 device (/dev/video0), an RTSP or HTTP URL, a video file (looped) or an FFmpeg "
        "lavfi graph (lavfi:testsrc2=size=640x480:rate=30)",
    )
    camera_source_right: str = Field(
        "none",
        max_length=2000,
        description="the stereo camera's right eye, as camera_source (none: a single camera); "
        "the console shows the left eye, both side by side, or a red-cyan anaglyph",
    )
    camera_fps: float = Field(
        30.0, ge=1.0, le=120.0, description="frame rate of a file or lavfi source, asked of a device [1/s]"
    )
    camera_width: int | None = Field(None, ge=16, le=7680, description="scale frames to this width [px]")
    camera_height: int | None = Field(None, ge=16, le=4320, description="and this height [px]")
    camera_options: dict[str, str] = Field(
        default_factory=dict,
        description='FFmpeg options for opening the source, JSON: {"rtsp_transport": "tcp"}',
    )
    video_halt_ms: float = Field(
        500.0,
        ge=0.0,
        le=10000.0,
        description="with a camera, the robots halt when the controlling console's video is "
        "older than this (camera video lost) [ms]; 0 turns it off",
    )
    video_codec: Literal["vp8", "h264"] = Field("vp8", description="the WebRTC video codec")
    video_max_bitrate_kbps: int = Field(
        1500, ge=100, le=50000, description="the most the camera's video may send to one viewer [kbit/s]"
    )
    video_max_viewers: int = Field(8, ge=1, le=64, description="consoles receiving the video at once")
    ice_servers: list[dict[str, str | list[str]]] = Field(
        default_factory=list,
        description='STUN / TURN servers for video across NAT, JSON: [{"urls": "stun:stun.plant:3478"}, '
        '{"urls": "turn:turn.plant:3478", "username": "u", "credential": "p"}] (empty: a LAN)',
    )
    session_hours: float = Field(12.0, gt=0.0, le=24.0 * 30, description="login lifetime [h]")
    secure_cookies: bool = Field(False, description="mark the session cookie Secure (behind TLS)")

    @field_validator("camera_source", "camera_source_right")
    @classmethod
    def _a_camera_source(cls, value: str) -> str:
        if value.strip().lower() != "none":
            parse_source(value)  # CameraSourceError is a ValueError: a clear settings error
        return value

    @field_validator("ice_servers")
    @classmethod
    def _ice_servers_have_urls(
        cls, servers: list[dict[str, str | list[str]]]
    ) -> list[dict[str, str | list[str]]]:
        for server in servers:
            urls = server.get("urls")
            listed = [urls] if isinstance(urls, str) else urls
            if not listed or not all(
                isinstance(u, str) and u.startswith(("stun:", "turn:", "turns:")) for u in listed
            ):
                raise ValueError(f"an ICE server needs urls starting stun:, turn: or turns:, got {server!r}")
            if set(server) - {"urls", "username", "credential"}:
                raise ValueError(
                    f"an ICE server has urls, username and credential only, got {sorted(server)}"
                )
        return servers

    @model_validator(mode="after")
    def _camera_size_whole(self) -> Settings:
        if (self.camera_width is None) != (self.camera_height is None):
            raise ValueError("camera_width and camera_height go together")
        if (
            self.camera_source.strip().lower() == "none"
            and self.camera_source_right.strip().lower() != "none"
        ):
            raise ValueError("camera_source_right is the right eye of camera_source: set camera_source too")
        return self

    @field_validator("trusted_proxies")
    @classmethod
    def _proxies_are_addresses(cls, proxies: list[str]) -> list[str]:
        for proxy in proxies:
            try:
                ipaddress.ip_network(proxy, strict=False)
            except ValueError:
                raise ValueError(
                    f"trusted proxy {proxy!r} is not an IP address or network "
                    "(a '*' would let any client choose its own address)"
                ) from None
        return proxies

    @model_validator(mode="after")
    def _zoom_limits_nest(self) -> Settings:
        if not self.zoom_min_m <= self.nominal_zoom_m <= self.zoom_max_m:
            raise ValueError("need zoom_min_m <= nominal_zoom_m <= zoom_max_m")
        return self

    @model_validator(mode="after")
    def _spin_on_a_core_of_its_own(self) -> Settings:
        if self.control_wait == "spin" and self.control_realtime_priority > 0:
            raise ValueError(
                "control_wait=spin with a control_realtime_priority would starve every other "
                "task on the loop's core (a SCHED_FIFO thread that never sleeps); choose one"
            )
        if self.control_wait == "spin" and self.control_cpu is None:
            raise ValueError(
                "control_wait=spin needs control_cpu: a loop spinning on any CPU takes turns "
                "from the web server (at 250 Hz: 1.7% late ticks against 0.5% sleeping)"
            )
        return self

    @model_validator(mode="after")
    def _cpu_for_a_process(self) -> Settings:
        if self.control_cpu is not None and not self.control_process:
            raise ValueError("control_cpu pins the control process: it needs control_process=true")
        return self

    @field_validator("rsi_cycle_ms")
    @classmethod
    def _an_rsi_cycle(cls, value: int) -> int:
        if value not in (4, 12):
            raise ValueError("an RSI cycle is 4 ms (#IPO_FAST) or 12 ms (#IPO)")
        return value

    @model_validator(mode="after")
    def _rsi_ports_differ(self) -> Settings:
        if self.fr_driver == self.gr_driver == "rsi" and self.fr_rsi_port == self.gr_rsi_port:
            raise ValueError("fr_rsi_port and gr_rsi_port must differ: each robot has its own link")
        if self.rsi_cpu is not None and self.rsi_answer != "process":
            raise ValueError("rsi_cpu pins the RSI answering processes: it needs rsi_answer=process")
        if self.rsi_cpu is not None and self.rsi_cpu == self.control_cpu and self.control_wait == "spin":
            raise ValueError(
                "rsi_cpu is control_cpu, where the loop spins (control_wait=spin): the RSI "
                "answers would wait for its turns; choose another CPU or control_wait=sleep"
            )
        if self.rsi_realtime_priority > 0 and self.rsi_answer != "process":
            raise ValueError(
                "rsi_realtime_priority needs rsi_answer=process: a real-time thread that shares "
                "the control process's GIL made answers far later (docs/performance.md)"
            )
        return self

    @property
    def resolved_database_url(self) -> str:
        """The database URL, defaulting to an SQLite file in ``data_dir``."""
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'learning-camera.sqlite3').resolve()}"

    @property
    def resolved_recordings_dir(self) -> Path:
        """The recordings' folder, defaulting to ``recordings`` in ``data_dir``."""
        return self.recordings_dir or self.data_dir / "recordings"

    @property
    def video_halt_s(self) -> float | None:
        """[s] the oldest camera video the controlling console may drive on (None: no check)."""
        if self.camera_source.strip().lower() == "none" or self.video_halt_ms == 0:
            return None
        return self.video_halt_ms / 1000.0

    @property
    def train_every(self) -> int:
        """Control ticks per policy tick."""
        return max(1, round(self.control_rate_hz / self.policy_rate_hz))


def settings_help() -> str:
    """A table of the settings: environment variable, default and meaning."""
    lines = ["settings (environment variables):"]
    for name, field in Settings.model_fields.items():
        default = field.get_default(call_default_factory=True)
        default = "(unset)" if default is None else default
        lines.append(f"  LCP_{name.upper():<24} {default!s:<18} {field.description}")
    return "\n".join(lines)
