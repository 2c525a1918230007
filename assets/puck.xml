<!-- Double-integrator puck: a disc sliding in the plane under two force actuators, the
     true-world counterpart of systems.DoubleIntegrator (dim = 2).

     Frames: body `base` on slide joints `slide_x`, `slide_y`; site `imu` at its centre, so
     qpos = (x, y). The puck hovers 1 cm above the floor like an air-hockey puck: it never
     touches it, so there is no friction and q'' = F / m exactly (no damping, no armature).
     Its geom keeps MuJoCo's default contact bit, so it does collide with obstacles.

     The numbers describe a 1 kg puck of radius 0.2 m with |F| <= 1 N (accel_max = 1 m/s²);
     wf_mujoco.sim.robots.robot_spec sizes it to a footprint and sets the force range to
     mass · accel_max. -->
<mujoco model="puck">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <default>
    <joint damping="0" armature="0"/>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 10" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="5" conaffinity="5"
          rgba="0.85 0.85 0.85 1"/>
    <body name="base" pos="0 0 0.06">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <joint name="slide_y" type="slide" axis="0 1 0"/>
      <geom name="puck" type="cylinder" size="0.2 0.05" mass="1.0" group="0"
            rgba="0.2 0.4 0.8 1"/>
      <site name="imu" size="0.02" rgba="1 0 0 1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="force_x" joint="slide_x" gear="1" ctrlrange="-1 1"/>
    <motor name="force_y" joint="slide_y" gear="1" ctrlrange="-1 1"/>
  </actuator>
  <sensor>
    <framepos name="position" objtype="site" objname="imu"/>
    <framelinvel name="velocity" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
