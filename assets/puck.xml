<!-- Double-integrator puck: a disc sliding on the plane under two force actuators.
     With no friction against the floor (contype/conaffinity off for the floor pair)
     and no damping, q'' = F / m: the true-world counterpart of systems.DoubleIntegrator. -->
<mujoco model="puck">
  <compiler angle="radian"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <joint damping="0" armature="0"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05" rgba="0.85 0.85 0.85 1"/>
    <body name="puck" pos="0 0 0.05">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <joint name="slide_y" type="slide" axis="0 1 0"/>
      <geom name="puck_geom" type="cylinder" size="0.2 0.05" mass="1.0" rgba="0.2 0.4 0.8 1"
            contype="0" conaffinity="0"/>
      <site name="puck_centre" pos="0 0 0" size="0.02"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="force_x" joint="slide_x" gear="1" ctrlrange="-1 1" ctrllimited="true"/>
    <motor name="force_y" joint="slide_y" gear="1" ctrlrange="-1 1" ctrllimited="true"/>
  </actuator>
  <sensor>
    <framepos name="position" objtype="site" objname="puck_centre"/>
    <framelinvel name="velocity" objtype="site" objname="puck_centre"/>
  </sensor>
</mujoco>
