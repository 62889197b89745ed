"""The exception family of the control package."""


class ControlError(ValueError):
    """A control parameter or command that the controller cannot accept."""
