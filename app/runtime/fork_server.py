"""What the fork server of the control processes imports before it forks any: imported by
that process only (:func:`app.runtime.process_control.child_context`).

The fork server is in the service's process group, so a SIGTERM to the group (systemd's
stop, ``timeout``, a supervisor) reaches it too. Dead, it would take with it what
:mod:`multiprocessing` knows of its children: their exit codes, ``join`` and ``kill``, and
the service could then neither wait for the control process's stop sequence (halt, the
robots' clean RSI stop, the commit) nor kill a hung one. So it ignores SIGTERM, as the
control processes themselves do, and ends with the service (its pipe from the service
closes). SIGINT it ignores already.
"""

from __future__ import annotations

import signal

import app.runtime.control_child  # noqa: F401  (imported here once, for every child forked)

signal.signal(signal.SIGTERM, signal.SIG_IGN)
