<!-- Lunar lander of eq. (4): a body that does not rotate, on slide joints `slide_x`
     (horizontal) and `slide_z` (vertical, up), under lunar gravity, with three on/off
     thrusters. The thruster on the left side pushes +x, the one on the right pushes -x,
     the one underneath pushes +z.

     Frames: body `base` and site `imu` are at the centre of the lander's rectangle. The
     slide joints' reference values equal the body's position, so qpos = (x, z) of the
     centre in world coordinates (here it starts 2 m up). The numbers describe the
     canyon-landing scenario: m = 1 kg, f_l = f_r = 1 N, f_u = 3 N, g = 1.62 m/s², a 1.0 m
     wide, 0.8 m tall rectangle; legs reach its bottom corners. wf_mujoco.sim.robots.
     robot_spec resizes it and sets mass, thrusts and gravity from the system.

     Thrusters: general actuators with site transmission along each site's z axis, gain =
     thrust (N), ctrl in [0, 1], and a first-order lag act' = (ctrl - act) / 0.05 s
     (dyntype filterexact: the exact discretisation of that lag, so the time constant does
     not depend on the time step). Contact: hull and legs keep MuJoCo's default bit, so
     they touch the floor and obstacles (a landing pad). -->
<mujoco model="lander">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -1.62" integrator="implicitfast"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <default>
    <geom friction="1 0.005 0.0001" condim="3"/>
    <default class="thruster">
      <site type="cylinder" size="0.04 0.03" rgba="1 0.5 0 1"/>
      <general gear="0 0 1 0 0 0" dyntype="filterexact" dynprm="0.05" gaintype="fixed"
               biastype="none" ctrlrange="0 1"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 -5 10" dir="0 0.5 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="5" conaffinity="5"
          rgba="0.6 0.6 0.6 1"/>
    <body name="base" pos="0 0 2">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <joint name="slide_z" type="slide" axis="0 0 1" ref="2"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.08333333333333333 0.13666666666666666 0.11333333333333333"/>
      <site name="imu" size="0.02" rgba="1 0 0 1"/>
      <geom name="hull" type="box" size="0.3 0.3 0.2" pos="0 0 0.16" group="0"
            rgba="0.85 0.85 0.75 1"/>
      <geom name="leg_left" type="capsule" size="0.024" fromto="-0.25 0 0 -0.44 0 -0.376"
            group="0" rgba="0.4 0.4 0.4 1"/>
      <geom name="leg_right" type="capsule" size="0.024" fromto="0.25 0 0 0.44 0 -0.376"
            group="0" rgba="0.4 0.4 0.4 1"/>
      <site name="thruster_left" class="thruster" pos="-0.3 0 0.16" zaxis="1 0 0"/>
      <site name="thruster_right" class="thruster" pos="0.3 0 0.16" zaxis="-1 0 0"/>
      <site name="thruster_up" class="thruster" pos="0 0 -0.04" zaxis="0 0 1"/>
    </body>
  </worldbody>
  <actuator>
    <general name="thrust_left" class="thruster" site="thruster_left" gainprm="1"/>
    <general name="thrust_right" class="thruster" site="thruster_right" gainprm="1"/>
    <general name="thrust_up" class="thruster" site="thruster_up" gainprm="3"/>
  </actuator>
  <sensor>
    <framepos name="position" objtype="site" objname="imu"/>
    <framelinvel name="velocity" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
