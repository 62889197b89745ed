"""The learning camera platform: active camera control that learns operator preferences."""

from pathlib import Path

__version__ = "0.1.0"

#: Repository root (the folder holding ``robots/`` and ``static/``).
PROJECT_ROOT = Path(__file__).resolve().parent.parent
#: Folder with the URDFs and the cell description.
ROBOTS_DIR = PROJECT_ROOT / "robots"
