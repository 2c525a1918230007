<!-- Simple car (eq. (2)): a chassis on a free joint, Ackermann-steered front wheels on
     position servos, rear wheels driven by velocity servos. The wheels roll on the floor
     through friction, so the car can skid; nothing is pushed kinematically.

     Frames: body `base` has its origin at the rear-axle midpoint, at wheel-centre height,
     x forward; site `imu` sits there (the reference point (x, y) of the simplified model).
     The numbers describe SimpleCar(wheelbase=1, phi_max=0.6) with the open-field footprint
     (1.2 m x 0.6 m, centre 0.4 m ahead of the rear axle): wheel radius 0.125 L, track
     0.45 L, 150 kg per m² of footprint. wf_mujoco.sim.robots.robot_spec resizes it all.

     Contact bits: bit 0 (value 1) is MuJoCo's default, which obstacles keep; bit 2
     (value 4) is the ground. The floor carries both. Wheels carry only the ground bit, so
     they touch the floor and nothing else; the chassis box (the planning footprint) carries
     bit 0, so it is what meets obstacles.

     Wheels: each is a massless collision sphere (invisible) plus a visual cylinder that
     carries the mass. A sphere touches flat ground at the same point as a cylinder of its
     radius, in one contact instead of two; a cylinder's two contacts at the tread edges
     scrub against each other on a curve (measured: 23 % less yaw rate than commanded and
     steering short of its target), while spheres track the kinematic yaw rate to 0.3 % at
     half the cost. Since wheels only touch the ground, the sphere's width never matters.

     Servos: rear velocity servos with kv = M r² / (2 · 0.1 s) (speed time constant 0.1 s
     under rolling, torque limit M g r / 2 each, so hard commands spin the wheels); steering
     position servos on an armature of 0.2 M r², critically damped at 20 rad/s. -->
<mujoco model="car">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast" cone="elliptic"
          impratio="10"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <default>
    <geom friction="1 0.005 0.0001" condim="3"/>
    <default class="wheel">
      <geom type="sphere" size="0.125" mass="0" contype="4" conaffinity="4" group="1"
            rgba="0 0 0 0"/>
      <joint type="hinge" axis="0 1 0" damping="0.009365625"/>
      <default class="wheel_visual">
        <geom type="cylinder" zaxis="0 1 0" size="0.125 0.0375" mass="2.7" contype="0"
              conaffinity="0" group="2" rgba="0.15 0.15 0.15 1"/>
      </default>
    </default>
    <default class="steer">
      <joint type="hinge" axis="0 0 1" range="-1.5 1.5" armature="0.374625"/>
      <position kp="149.85" kv="14.985" ctrlrange="-1.5 1.5"/>
    </default>
    <default class="drive">
      <velocity kv="9.365625" forcerange="-73.501425 73.501425"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 10" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="5" conaffinity="5"
          rgba="0.8 0.8 0.8 1"/>
    <body name="base" pos="0 0 0.125">
      <freejoint name="root"/>
      <site name="imu" size="0.02" rgba="1 0 0 1"/>
      <geom name="chassis" type="box" size="0.6 0.3 0.075" pos="0.4 0 0.0125" mass="108"
            group="0" rgba="0.8 0.2 0.2 1"/>
      <body name="wheel_rl" pos="0 0.225 0">
        <joint name="wheel_rl" class="wheel"/>
        <geom name="wheel_rl" class="wheel"/>
        <geom name="wheel_rl_visual" class="wheel_visual"/>
      </body>
      <body name="wheel_rr" pos="0 -0.225 0">
        <joint name="wheel_rr" class="wheel"/>
        <geom name="wheel_rr" class="wheel"/>
        <geom name="wheel_rr_visual" class="wheel_visual"/>
      </body>
      <body name="knuckle_fl" pos="1 0.225 0">
        <joint name="steer_fl" class="steer"/>
        <inertial pos="0 0 0" mass="0.54" diaginertia="0.0003375 0.0003375 0.0003375"/>
        <body name="wheel_fl">
          <joint name="wheel_fl" class="wheel"/>
          <geom name="wheel_fl" class="wheel"/>
          <geom name="wheel_fl_visual" class="wheel_visual"/>
        </body>
      </body>
      <body name="knuckle_fr" pos="1 -0.225 0">
        <joint name="steer_fr" class="steer"/>
        <inertial pos="0 0 0" mass="0.54" diaginertia="0.0003375 0.0003375 0.0003375"/>
        <body name="wheel_fr">
          <joint name="wheel_fr" class="wheel"/>
          <geom name="wheel_fr" class="wheel"/>
          <geom name="wheel_fr_visual" class="wheel_visual"/>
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
  </sensor>
</mujoco>
