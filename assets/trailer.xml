<!-- Car with one trailer (Section II-A): the car of car.xml as tractor, plus a trailer on a
     passive vertical hinge `hitch_1` at the tractor's rear-axle midpoint (where the
     kinematic model hitches it, systems/trailers.py). Trailer i's frame has its origin at
     its hitch; its axle midpoint, site `trailer_i_axle`, is d_i behind, and trailer i+1
     hangs from that site. robot_spec replicates `trailer_1` for k > 1 trailers (`hitch_i`,
     `trailer_i`, `trailer_i_axle`, `trailer_i_wheel_l`/`_r`, sensor `hitch_i_angle`).

     The numbers describe the trailer-yard scenario: wheelbase L = 2.5 m, tractor footprint
     3.5 m x 1.8 m centred 1.2 m ahead of the rear axle, hitch length d_1 = 4 m, trailer
     5 m x 2 m centred 1.5 m ahead of its axle. Conventions, contact bits, wheels and servo
     tuning as in car.xml; the drive gain counts the trailer's mass too. Trailer wheels have
     the tractor's radius, so the trailer rides level on its rigid vertical hinge. -->
<mujoco model="trailer">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast" cone="elliptic"
          impratio="10"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <default>
    <geom friction="1 0.005 0.0001" condim="3"/>
    <default class="wheel">
      <geom type="sphere" size="0.3125" mass="0" contype="4" conaffinity="4" group="1"
            rgba="0 0 0 0"/>
      <joint type="hinge" axis="0 1 0" damping="1.2812255859375"/>
      <default class="wheel_visual">
        <geom type="cylinder" zaxis="0 1 0" size="0.3125 0.09375" mass="23.625" contype="0"
              conaffinity="0" group="2" rgba="0.15 0.15 0.15 1"/>
      </default>
    </default>
    <default class="steer">
      <joint type="hinge" axis="0 0 1" range="-1.5 1.5" armature="20.4873046875"/>
      <position kp="8194.921875" kv="819.4921875" ctrlrange="-1.5 1.5"/>
    </default>
    <default class="drive">
      <velocity kv="1281.2255859375" forcerange="-4022.023359375 4022.023359375"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="5" conaffinity="5"
          rgba="0.8 0.8 0.8 1"/>
    <body name="base" pos="0 0 0.3125">
      <freejoint name="root"/>
      <site name="imu" size="0.05" rgba="1 0 0 1"/>
      <geom name="chassis" type="box" size="1.75 0.9 0.225" pos="1.2 0 0.06875" mass="945"
            group="0" rgba="0.8 0.2 0.2 1"/>
      <body name="wheel_rl" pos="0 0.5625 0">
        <joint name="wheel_rl" class="wheel"/>
        <geom name="wheel_rl" class="wheel"/>
        <geom name="wheel_rl_visual" class="wheel_visual"/>
      </body>
      <body name="wheel_rr" pos="0 -0.5625 0">
        <joint name="wheel_rr" class="wheel"/>
        <geom name="wheel_rr" class="wheel"/>
        <geom name="wheel_rr_visual" class="wheel_visual"/>
      </body>
      <body name="knuckle_fl" pos="2.5 0.5625 0">
        <joint name="steer_fl" class="steer"/>
        <inertial pos="0 0 0" mass="4.725" diaginertia="0.01845703125 0.01845703125 0.01845703125"/>
        <body name="wheel_fl">
          <joint name="wheel_fl" class="wheel"/>
          <geom name="wheel_fl" class="wheel"/>
          <geom name="wheel_fl_visual" class="wheel_visual"/>
        </body>
      </body>
      <body name="knuckle_fr" pos="2.5 -0.5625 0">
        <joint name="steer_fr" class="steer"/>
        <inertial pos="0 0 0" mass="4.725" diaginertia="0.01845703125 0.01845703125 0.01845703125"/>
        <body name="wheel_fr">
          <joint name="wheel_fr" class="wheel"/>
          <geom name="wheel_fr" class="wheel"/>
          <geom name="wheel_fr_visual" class="wheel_visual"/>
        </body>
      </body>
      <body name="trailer_1">
        <joint name="hitch_1" type="hinge" axis="0 0 1" damping="0"/>
        <geom name="trailer_1_chassis" type="box" size="2.5 1 0.25" pos="-2.5 0 0.09375"
              mass="1500" group="0" rgba="0.2 0.4 0.8 1"/>
        <site name="trailer_1_axle" pos="-4 0 0" size="0.05" rgba="1 0 0 1"/>
        <body name="trailer_1_wheel_l" pos="-4 0.8 0">
          <joint name="trailer_1_wheel_l" class="wheel" damping="0.732421875"/>
          <geom name="trailer_1_wheel_l" class="wheel"/>
          <geom name="trailer_1_wheel_l_visual" class="wheel_visual" mass="37.5"/>
        </body>
        <body name="trailer_1_wheel_r" pos="-4 -0.8 0">
          <joint name="trailer_1_wheel_r" class="wheel" damping="0.732421875"/>
          <geom name="trailer_1_wheel_r" class="wheel"/>
          <geom name="trailer_1_wheel_r_visual" class="wheel_visual" mass="37.5"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="steer_fl" class="steer" joint="steer_fl"/>
    <position name="steer_fr" class="steer" joint="steer_fr"/>
    <velocity name="drive_rl" class="drive" joint="wheel_rl"/>
    <velocity name="drive_rr" class="drive" joint="wheel_rr"/>
  </actuator>
  <sensor>
    <framepos name="position" objtype="site" objname="imu"/>
    <framequat name="orientation" objtype="site" objname="imu"/>
    <framelinvel name="velocity" objtype="site" objname="imu"/>
    <gyro name="gyro" site="imu"/>
    <jointpos name="encoder_rl" joint="wheel_rl"/>
    <jointpos name="encoder_rr" joint="wheel_rr"/>
    <jointpos name="hitch_1_angle" joint="hitch_1"/>
  </sensor>
</mujoco>
