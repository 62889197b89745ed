"""The login limiter on its own, with a clock of the test's: growing delays per account,
device cookies that keep the real operator in, the per-address cap, no race, bounded."""

from __future__ import annotations

import threading

import pytest

from app.accounts.login_limiter import FORGET_AFTER, LoginLimiter


class Clock:
    """A monotonic clock the test moves."""

    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock() -> Clock:
    return Clock()


def _fail(
    limiter: LoginLimiter, name: str = "admin", address: str = "203.0.113.9", device: str | None = None
) -> float:
    """One wrong password (if allowed): returns the wait, 0 if it was tried."""
    return limiter.attempt(name, address, device)


def test_five_failures_are_free_then_the_delay_doubles_up_to_a_minute(clock):
    limiter = LoginLimiter(clock=clock)
    assert [_fail(limiter) for _ in range(5)] == [0.0] * 5
    delays = []
    for _ in range(9):
        wait = _fail(limiter)
        assert wait > 0, "in back-off: refused whatever the password"
        delays.append(wait)
        clock.now += wait  # wait it out, then fail once more
        assert _fail(limiter) == 0.0
    assert delays == [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 60.0, 60.0, 60.0]


def test_the_right_password_in_back_off_is_refused_and_ends_it_after(clock):
    limiter = LoginLimiter(clock=clock)
    for _ in range(5):
        _fail(limiter)
    assert limiter.attempt("admin", "198.51.100.1") == pytest.approx(1.0), "not keyed on the address"
    clock.now += 1.0
    assert limiter.attempt("admin", "198.51.100.1") == 0.0
    limiter.succeeded("admin", "198.51.100.1")
    assert [_fail(limiter) for _ in range(5)] == [0.0] * 5, "a success ends the back-off"


def test_a_device_that_logged_in_before_is_not_held_by_others_guesses(clock):
    limiter = LoginLimiter(clock=clock)
    assert limiter.attempt("admin", "203.0.113.7") == 0.0
    device = limiter.succeeded("admin", "203.0.113.7")
    for i in range(30):  # attackers (many addresses) keep the account in back-off
        wait = _fail(limiter, address=f"198.51.100.{i}")
        if wait > 0:
            clock.now += wait
            assert _fail(limiter, address=f"198.51.100.{i}") == 0.0
    assert _fail(limiter, address="198.51.100.200") == pytest.approx(60.0)
    assert limiter.attempt("admin", "203.0.113.7") > 0, "a fresh browser waits"
    assert limiter.attempt("admin", "203.0.113.7", device) == 0.0, "the admin's own browser does not"
    assert limiter.succeeded("admin", "203.0.113.7", device) == device


def test_a_device_token_counts_only_for_its_own_account_and_has_its_own_back_off(clock):
    limiter = LoginLimiter(clock=clock)
    limiter.attempt("bob", "203.0.113.7")
    device = limiter.succeeded("bob", "203.0.113.7")
    assert limiter.is_trusted_device("bob", device)
    assert not limiter.is_trusted_device("admin", device)
    assert not limiter.is_trusted_device("bob", "made-up")
    for _ in range(5):
        assert limiter.attempt("bob", "203.0.113.7", device) == 0.0
    assert limiter.attempt("bob", "203.0.113.7", device) == pytest.approx(1.0), "a stolen cookie is throttled"
    assert limiter.attempt("bob", "203.0.113.8") == 0.0, "and its failures are not the account's"


def test_failures_are_forgotten_after_an_hour(clock):
    limiter = LoginLimiter(clock=clock)
    for _ in range(5):
        _fail(limiter)
    clock.now += FORGET_AFTER + 1
    assert [_fail(limiter) for _ in range(5)] == [0.0] * 5


def test_one_address_spraying_many_accounts_is_capped(clock):
    limiter = LoginLimiter(clock=clock, address_failures=20, address_window=600.0)
    limiter.attempt("bob", "203.0.113.7")
    bobs_device = limiter.succeeded("bob", "203.0.113.7")
    for i in range(20):
        assert _fail(limiter, f"user{i}", "198.51.100.66") == 0.0
    wait = _fail(limiter, "someone-else", "198.51.100.66")
    assert wait == pytest.approx(600.0)
    assert _fail(limiter, "someone-else", "198.51.100.67") == 0.0, "another address is not held"
    assert limiter.attempt("bob", "198.51.100.66", bobs_device) == 0.0, "nor a trusted device there"
    clock.now += 601.0
    assert _fail(limiter, "someone-else", "198.51.100.66") == 0.0


def test_a_success_takes_back_its_provisional_address_failure(clock):
    limiter = LoginLimiter(clock=clock, address_failures=3)
    for _ in range(10):
        assert limiter.attempt("bob", "203.0.113.7") == 0.0
        limiter.succeeded("bob", "203.0.113.7")


def test_a_burst_of_parallel_guesses_gets_only_the_free_tries():
    limiter = LoginLimiter()
    barrier = threading.Barrier(50)
    allowed: list[bool] = []

    def guess() -> None:
        barrier.wait()
        allowed.append(limiter.attempt("admin", "198.51.100.66") == 0.0)

    threads = [threading.Thread(target=guess) for _ in range(50)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert sum(allowed) == 5


def test_random_names_cannot_fill_the_memory(clock):
    limiter = LoginLimiter(clock=clock, max_tracked=100, address_failures=10**9)
    for i in range(5000):
        limiter.attempt(f"name{i}", f"198.51.{i // 250}.{i % 250}")
    assert len(limiter._accounts) <= 100 and len(limiter._addresses) <= 100


def test_refused_attempts_under_other_names_cannot_push_an_accounts_back_off_out(clock):
    limiter = LoginLimiter(clock=clock, max_tracked=50, address_failures=20)
    for _ in range(6):
        _fail(limiter, "admin", address="198.51.100.1")  # admin is now in back-off
    assert _fail(limiter, "admin", address="198.51.100.2") > 0
    for i in range(20):  # a second address reaches its own cap ...
        _fail(limiter, f"guess{i}", address="198.51.100.3")
    for i in range(5000):  # ... and floods names it is refused for: no entry each
        assert _fail(limiter, f"flood{i}", address="198.51.100.3") > 0
    assert _fail(limiter, "admin", address="198.51.100.4") > 0, "admin's back-off was flushed"
