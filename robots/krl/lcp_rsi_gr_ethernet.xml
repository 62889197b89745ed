<?xml version="1.0" encoding="utf-8"?>
<!-- RSI Ethernet object of the GR (learning camera platform). KUKA.RobotSensorInterface:
     the controller sends <Rob> to IP_NUMBER:PORT every cycle and takes the <Sen Type="SENTYPE">
     answer. Set IP_NUMBER to the cell PC's address on the RSI network; PORT and SENTYPE must
     match the service's LCP_GR_RSI_PORT and LCP_RSI_SEN_TYPE. -->
<ROOT>
  <CONFIG>
    <IP_NUMBER>192.168.1.10</IP_NUMBER>
    <PORT>49153</PORT>
    <SENTYPE>ImFree</SENTYPE>
    <ONLYSEND>FALSE</ONLYSEND>
  </CONFIG>
  <!-- Robot to PC: Cartesian actual/setpoint, axis actual/setpoint [deg], external axes [mm], the late-answer count. -->
  <SEND>
    <ELEMENTS>
      <ELEMENT TAG="DEF_RIst" TYPE="DOUBLE" INDX="INTERNAL"/>
      <ELEMENT TAG="DEF_RSol" TYPE="DOUBLE" INDX="INTERNAL"/>
      <ELEMENT TAG="DEF_AIPos" TYPE="DOUBLE" INDX="INTERNAL"/>
      <ELEMENT TAG="DEF_ASPos" TYPE="DOUBLE" INDX="INTERNAL"/>
      <ELEMENT TAG="DEF_EIPos" TYPE="DOUBLE" INDX="INTERNAL"/>
      <ELEMENT TAG="DEF_ESPos" TYPE="DOUBLE" INDX="INTERNAL"/>
      <ELEMENT TAG="DEF_Delay" TYPE="LONG" INDX="INTERNAL"/>
    </ELEMENTS>
  </SEND>
  <!-- PC to robot: absolute axis corrections, channel INDX feeds the context's objects.
       HOLDON="1": a late answer keeps the last value (0 would reset it: a jump to the start). -->
  <RECEIVE>
    <ELEMENTS>
      <ELEMENT TAG="AK.A1" TYPE="DOUBLE" INDX="1" HOLDON="1"/>
      <ELEMENT TAG="AK.A2" TYPE="DOUBLE" INDX="2" HOLDON="1"/>
      <ELEMENT TAG="AK.A3" TYPE="DOUBLE" INDX="3" HOLDON="1"/>
      <ELEMENT TAG="AK.A4" TYPE="DOUBLE" INDX="4" HOLDON="1"/>
      <ELEMENT TAG="AK.A5" TYPE="DOUBLE" INDX="5" HOLDON="1"/>
      <ELEMENT TAG="AK.A6" TYPE="DOUBLE" INDX="6" HOLDON="1"/>
      <ELEMENT TAG="EK.E1" TYPE="DOUBLE" INDX="7" HOLDON="1"/>
      <ELEMENT TAG="EK.E2" TYPE="DOUBLE" INDX="8" HOLDON="1"/>
      <ELEMENT TAG="EK.E3" TYPE="DOUBLE" INDX="9" HOLDON="1"/>
      <!-- Stop = 1: the context's Stop object ends RSI_MOVECORR (a clean stop). HOLDON="0":
           a missing or late value counts as 0. -->
      <ELEMENT TAG="Stop" TYPE="BOOL" INDX="10" HOLDON="0"/>
    </ELEMENTS>
  </RECEIVE>
</ROOT>
