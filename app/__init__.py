"""The learning camera platform: active camera control that learns operator preferences."""

# The robot files' folder, also under this older spelling; app/resources.py says where each of
# the package's files is (in a wheel and in a checkout).
from app.resources import ROBOTS_DIR

__all__ = ["ROBOTS_DIR", "__version__"]
__version__ = "0.1.0"
