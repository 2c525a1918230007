<!-- Differential drive (Roomba-like): a chassis on a free joint, two wheels driven by
     velocity servos, a frictionless caster in front and a second one behind that hovers
     a tenth of a wheel radius above the floor, to stop the robot tipping back.

     Frames: body `base` has its origin at the axle midpoint, at wheel-centre height, x
     forward; site `imu` sits there (the reference point (x, y) of the simplified model).
     The numbers describe the diff-drive-maze scenario: wheel radius r = 0.035 m, axle
     length b = 0.23 m, a disc footprint of radius 0.2 m, 28 kg per m² of footprint (3.5 kg),
     centre of mass 0.028 m ahead of the axle (a fifth of the weight on the caster).
     wf_mujoco.sim.robots.robot_spec resizes it all.

     Contact bits as in car.xml: the wheels and casters touch only the ground (bit 2); the
     chassis (the planning footprint) touches obstacles (bit 0). Wheels are massless
     collision spheres plus visual cylinders carrying the mass (see car.xml for why). The
     casters have priority 1 and condim 1, so their contacts are frictionless.

     Servos: kv = M r² / (2 · 0.05 s) (speed time constant 0.05 s under rolling), torque
     limit M g r / 2 each. -->
<mujoco model="diff_drive">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast" cone="elliptic"
          impratio="10"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>
  <default>
    <geom friction="1 0.005 0.0001" condim="3"/>
    <default class="wheel">
      <geom type="sphere" size="0.035" mass="0" contype="4" conaffinity="4" group="1"
            rgba="0 0 0 0"/>
      <joint type="hinge" axis="0 1 0" damping="4.7412916327977166e-05"/>
      <default class="wheel_visual">
        <geom type="cylinder" zaxis="0 1 0" size="0.035 0.0105" mass="0.17592918860102844"
              contype="0" conaffinity="0" group="2" rgba="0.15 0.15 0.15 1"/>
      </default>
    </default>
    <default class="caster">
      <geom type="sphere" size="0.0175" mass="0" contype="4" conaffinity="4" condim="1"
            priority="1" group="1" rgba="0.5 0.5 0.5 1"/>
    </default>
    <default class="drive">
      <velocity kv="0.047412916327977166" forcerange="-0.6644581559677942 0.6644581559677942"
                ctrlrange="-10 10"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="5" conaffinity="5"
          rgba="0.8 0.8 0.8 1"/>
    <body name="base" pos="0 0 0.035">
      <freejoint name="root"/>
      <inertial pos="0.028 0 0.01375" mass="3.5185837720205684"
                diaginertia="0.037062415731949995 0.037062415731949995 0.07037167544041138"/>
      <site name="imu" size="0.01" rgba="1 0 0 1"/>
      <geom name="chassis" type="cylinder" size="0.2 0.04" pos="0 0 0.01375" group="0"
            rgba="0.3 0.3 0.35 1"/>
      <geom name="caster" class="caster" pos="0.14 0 -0.0175"/>
      <geom name="bumper" class="caster" pos="-0.14 0 -0.014"/>
      <body name="wheel_l" pos="0 0.115 0">
        <joint name="wheel_l" class="wheel"/>
        <geom name="wheel_l" class="wheel"/>
        <geom name="wheel_l_visual" class="wheel_visual"/>
      </body>
      <body name="wheel_r" pos="0 -0.115 0">
        <joint name="wheel_r" class="wheel"/>
        <geom name="wheel_r" class="wheel"/>
        <geom name="wheel_r_visual" class="wheel_visual"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="drive_l" class="drive" joint="wheel_l"/>
    <velocity name="drive_r" class="drive" joint="wheel_r"/>
  </actuator>
  <sensor>
    <framepos name="position" objtype="site" objname="imu"/>
    <framequat name="orientation" objtype="site" objname="imu"/>
    <framelinvel name="velocity" objtype="site" objname="imu"/>
    <gyro name="gyro" site="imu"/>
    <jointpos name="encoder_l" joint="wheel_l"/>
    <jointpos name="encoder_r" joint="wheel_r"/>
  </sensor>
</mujoco>
