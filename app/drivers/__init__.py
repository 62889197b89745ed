"""Drivers of the real robots: KUKA RSI (RobotSensorInterface) over Ethernet.

``rsi_xml`` reads and writes the datagrams, ``rsi_mapping`` ties model joints to RSI axes,
``rsi`` is the :class:`~app.control.robot_driver.RobotDriver` of one robot and
``rsi_robot`` a robot-side simulator for rehearsals and tests.
"""
