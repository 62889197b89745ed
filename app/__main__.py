"""``python -m app`` runs the ``learning-camera`` command."""

from app.cli import main

raise SystemExit(main())
