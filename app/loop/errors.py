"""The exception family of the loop package: what the loop refuses, and why.

Each kind answers differently at the boundary (:func:`app.runtime.control_core.as_control_error`):
a command refused in the loop's present state is the operator's to retry later; a loop
that cannot take one more request is unavailable for now. A built-in exception out of the
loop is never one of these: it is a fault of the code, reported as such.
"""


class LoopError(Exception):
    """A command the control loop did not carry out."""


class MovingError(LoopError):
    """A command that needs the robots at a standstill (a tool change), asked while they move."""


class LoopBusyError(LoopError):
    """The loop already holds as many requests for its next tick as it takes."""
