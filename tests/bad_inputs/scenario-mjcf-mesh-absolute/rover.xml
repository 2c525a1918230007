<mujoco model="rover">
  <asset><mesh name="m" file="/etc/passwd"/></asset>
</mujoco>
