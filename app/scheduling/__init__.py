"""Where and how the service's threads run: CPU affinity and real-time priority (Linux).

A bottom layer, importing nothing of the app: the control loop, the RSI drivers, the
control process and the benches all take their CPUs and priorities from here.
"""
