<mujoco model="rover">
  <include file="../../../../../../../etc/passwd"/>
</mujoco>
