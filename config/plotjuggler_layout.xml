<?xml version='1.0' encoding='UTF-8'?>
<!-- dftc_ros: errors, thrust and the Lyapunov function 𝒱 (docs/views.md). Open with
     File > Load layout, on a bag (Data: the MCAP of dftc_sim) or a live run
     (Streaming: ROS2 Topic Subscriber, topics certificate_fields and force_setpoint).
     The series are those that PlotJuggler's ROS 2 parser makes: a DiagnosticArray
     becomes /topic/<status name>/<key>, any other message /topic/<field>/<field>. -->
<root>
 <tabbed_widget name="Main Window" parent="main_window">
  <Tab containers="1" tab_name="dftc_ros">
   <Container>
    <DockSplitter orientation="-" count="3" sizes="0.333333;0.333333;0.333333">
     <DockArea name="position error b̃ (m)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/certificate_fields/certificate/ex" color="#1f77b4"/>
       <curve name="/certificate_fields/certificate/ey" color="#d62728"/>
       <curve name="/certificate_fields/certificate/ez" color="#1ac938"/>
      </plot>
     </DockArea>
     <DockArea name="thrust ‖F‖ and force (N)">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/certificate_fields/certificate/thrust" color="#000000"/>
       <curve name="/force_setpoint/wrench/force/x" color="#1f77b4"/>
       <curve name="/force_setpoint/wrench/force/y" color="#d62728"/>
       <curve name="/force_setpoint/wrench/force/z" color="#1ac938"/>
      </plot>
     </DockArea>
     <DockArea name="𝒱 and its rise">
      <plot mode="TimeSeries" flip_x="false" flip_y="false" style="Lines">
       <range left="0.000000" right="1.000000" top="1.000000" bottom="0.000000"/>
       <limitY/>
       <curve name="/certificate_fields/certificate/V" color="#9467bd"/>
       <curve name="/certificate_fields/certificate/dV" color="#ff7f0e"/>
       <curve name="/certificate_fields/certificate/V_position" color="#17becf"/>
      </plot>
     </DockArea>
    </DockSplitter>
   </Container>
  </Tab>
  <currentTabIndex index="0"/>
 </tabbed_widget>
 <use_relative_time_offset enabled="1"/>
</root>
