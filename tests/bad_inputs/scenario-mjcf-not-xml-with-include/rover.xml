<mujoco model="rover&unknown;">
  <include file="/etc/passwd"/>
</mujoco>
