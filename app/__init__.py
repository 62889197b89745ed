"""The learning camera platform: active camera control that learns operator preferences."""

__version__ = "0.1.0"
