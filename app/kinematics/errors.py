"""The exception family of the kinematics package."""


class KinematicsError(ValueError):
    """A model, frame, tool or configuration that the cell does not have or cannot take."""
