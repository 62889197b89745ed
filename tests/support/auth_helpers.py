"""Test helpers: an app with a known admin, logged-in clients, memories to import."""

from __future__ import annotations

import numpy as np

from app.api.messages import MEMORY_FORMAT
from app.learning import MRAN

ADMIN_PASSWORD = "test-admin-password"
TOOL = "laser_vibrometer"


def login(client, name: str = "admin", password: str = ADMIN_PASSWORD) -> str:
    """Log ``client`` in; returns the token (the client also keeps the cookie)."""
    answer = client.post("/api/login", json={"name": name, "password": password})
    assert answer.status_code == 200, answer.text
    return answer.json()["token"]


def bearer(token: str) -> dict[str, str]:
    """An Authorization header."""
    return {"Authorization": f"Bearer {token}"}


def network_with_units(count: int, seed: int = 4) -> MRAN:
    """An M-RAN with ``count`` units over the work volume, built by learning."""
    rng = np.random.default_rng(seed)
    net = MRAN(3, epsilon=0.01, kappa=0.5, first_width=0.1)
    while net.n_units < count:
        x = rng.uniform([1.8, -0.55, 0.6], [2.05, 0.55, 1.45])
        net.learn_one(x, float(rng.uniform(-0.5, 0.5)))
    return net


def memory_document(operator: str, tool: str, net: MRAN, revision: int = 1) -> dict:
    """An export document for ``net``."""
    state = net.to_state()
    return {
        "format": MEMORY_FORMAT,
        "version": 1,
        "operator": operator,
        "tool": tool,
        "revision": revision,
        "units": net.n_units,
        "parameters": state["params"],
        "network": state,
    }
