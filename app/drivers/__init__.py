"""Every driver of the robots, real and simulated, behind
:class:`app.control.robot_driver.RobotDriver`.

- ``simulated_servo``: the simulated robots (the default), ``simulated_drivers`` for the cell;
- ``rsi`` (and ``rsi_process``, its answering process with ``rsi_process_messages``): one KUKA
  robot over RSI (RobotSensorInterface); ``rsi_xml`` reads and writes the datagrams,
  ``rsi_mapping`` ties model joints to RSI axes, ``setpoint_trajectory`` makes the setpoints;
- ``sim.kr_c4``: a simulated KR C4 at the other end of an RSI link, for rehearsals and tests
  (``learning-camera rsi-robot``).
"""
