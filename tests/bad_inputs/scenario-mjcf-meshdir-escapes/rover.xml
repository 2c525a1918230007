<mujoco model="rover">
  <compiler meshdir="../../.."/>
  <asset><mesh name="m" file="rover.stl"/></asset>
</mujoco>
