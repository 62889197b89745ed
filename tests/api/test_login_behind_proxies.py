"""The login limit against a real server configured as ``learning-camera serve`` does it:
a spoofed ``X-Forwarded-For`` changes nothing unless the request comes from a proxy of
``LCP_TRUSTED_PROXIES``; behind such a proxy each client has its own address, and a
guesser cannot lock the real admin out of their own browser."""

from __future__ import annotations

import itertools
import time

import httpx
import pytest
from support.served_app import ADMIN_PASSWORD, start_server

pytestmark = pytest.mark.slow  # real servers behind proxies

WRONG = "not-the-password"


def _login(
    server,
    name: str = "admin",
    password: str = WRONG,
    forwarded_for: str | None = None,
    client: httpx.Client | None = None,
) -> httpx.Response:
    headers = {"X-Forwarded-For": forwarded_for} if forwarded_for else {}
    post = client.post if client is not None else httpx.post
    return post(server.http + "/api/login", json={"name": name, "password": password}, headers=headers)


@pytest.fixture
def direct(tmp_path):
    """No proxy is trusted (the default)."""
    running = start_server(tmp_path / "data")
    yield running
    running.stop()


@pytest.fixture
def behind_a_proxy(tmp_path):
    """A reverse proxy on 127.0.0.1 in front of the service (as docs/deployment.md's nginx)."""
    running = start_server(tmp_path / "data", LCP_TRUSTED_PROXIES='["127.0.0.1"]')
    yield running
    running.stop()


def test_a_spoofed_forwarded_for_does_not_escape_the_limit(direct):
    addresses = (f"198.51.100.{i}" for i in itertools.count(1))
    answers = [_login(direct, forwarded_for=next(addresses)) for _ in range(40)]
    codes = [answer.status_code for answer in answers]
    assert codes[:5] == [401] * 5 and codes[5] == 429
    # Only the back-offs that ran out meanwhile (1 s, 2 s, 4 s ...) let a guess through.
    assert codes.count(401) <= 8, f"rotating the header bought guesses: {codes}"
    assert set(codes) == {401, 429}
    # The delay grows with each failure after a back-off ran out (however fast the guesses
    # came: 40 answers may all fall within the first back-off of 1 s).
    for _ in range(3):
        waits = [int(a.headers["retry-after"]) for a in answers if a.status_code == 429]
        if max(waits) >= 2:
            break
        time.sleep(max(waits) + 0.2)  # the back-off runs out: one more guess counts
        answers = [_login(direct, forwarded_for=next(addresses)) for _ in range(3)]
    assert max(waits) >= 2, "the delay grows"
    seen = []  # (code, retry-after) of the guesses, for the failure's message
    deadline = time.monotonic() + 30.0  # a loaded machine's hashes take long: guesses by time
    while time.monotonic() < deadline:  # into a back-off that lasts a while yet
        refused = _login(direct, forwarded_for=next(addresses))
        seen.append((refused.status_code, refused.headers.get("retry-after")))
        if refused.status_code == 429 and int(refused.headers["retry-after"]) >= 2:
            break
    else:
        pytest.fail(f"no back-off of 2 s or more: {seen}")
    right = _login(direct, password=ADMIN_PASSWORD, forwarded_for=next(addresses))
    assert right.status_code == 429, "the right password waits out the back-off too"
    log = direct.log_path.read_text()
    assert "failed login for 'admin' from '127.0.0.1'" in log, "logged with the real peer"
    assert "198.51.100." not in log and WRONG not in log and ADMIN_PASSWORD not in log


def test_behind_a_trusted_proxy_each_client_has_its_own_address(behind_a_proxy):
    server = behind_a_proxy
    admin_browser = httpx.Client()
    try:
        first = _login(server, password=ADMIN_PASSWORD, forwarded_for="203.0.113.7", client=admin_browser)
        assert first.status_code == 200 and "lcp_device" in admin_browser.cookies
        # A guesser through the same proxy keeps the admin account in back-off ...
        guesses = [_login(server, forwarded_for="198.51.100.66").status_code for _ in range(8)]
        assert guesses[:5] == [401] * 5 and set(guesses[5:]) == {429}
        # ... a chain the guesser made up does not help: the proxy appends the real peer,
        # and the client is the last address that is not a trusted proxy.
        assert _login(server, forwarded_for="10.9.9.9, 198.51.100.66").status_code == 429
        # A fresh browser of the admin waits too, but the admin's own browser does not.
        assert _login(server, password=ADMIN_PASSWORD, forwarded_for="203.0.113.7").status_code == 429
        again = _login(server, password=ADMIN_PASSWORD, forwarded_for="203.0.113.7", client=admin_browser)
        assert again.status_code == 200
    finally:
        admin_browser.close()
    log = server.log_path.read_text()
    assert "failed login for 'admin' from '198.51.100.66'" in log
    assert WRONG not in log and ADMIN_PASSWORD not in log


def test_behind_a_trusted_proxy_one_address_spraying_names_is_capped(behind_a_proxy):
    server = behind_a_proxy
    codes = [_login(server, f"user{i}", forwarded_for="198.51.100.66").status_code for i in range(21)]
    assert codes[:20] == [401] * 20 and codes[20] == 429
    assert _login(server, "someone", forwarded_for="198.51.100.66").status_code == 429
    assert _login(server, "someone", forwarded_for="203.0.113.8").status_code == 401, (
        "another client behind the same proxy is not held"
    )
    assert _login(server, password=ADMIN_PASSWORD, forwarded_for="203.0.113.8").status_code == 200
