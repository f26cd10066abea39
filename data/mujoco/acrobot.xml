<!-- SPDX-License-Identifier: MIT -->
<!-- Acrobot (docs/mujoco.md#acrobot): two 1-m, 1-kg links (centres at 0.5 m), the shoulder
     passive and the elbow driven, as Spong's; qpos 0 of both hinges is upright. -->
<mujoco model="acrobot">
  <compiler angle="radian"/>
  <option timestep="0.005" gravity="0 0 -9.81" integrator="RK4"/>
  <worldbody>
    <body name="upper" pos="0 0 2.5">
      <joint name="shoulder" type="hinge" axis="0 1 0" damping="0.05"/>
      <inertial pos="0 0 0.5" mass="1" diaginertia="0.0833 0.0833 1e-4"/>
      <geom type="capsule" fromto="0 0 0 0 0 1" size="0.03" contype="0" conaffinity="0"/>
      <body name="lower" pos="0 0 1">
        <joint name="elbow" type="hinge" axis="0 1 0" damping="0.05"/>
        <inertial pos="0 0 0.5" mass="1" diaginertia="0.0833 0.0833 1e-4"/>
        <geom type="capsule" fromto="0 0 0 0 0 1" size="0.03" contype="0" conaffinity="0"/>
        <site name="tip" pos="0 0 1" size="0.04"/>
      </body>
    </body>
    <site name="top" pos="0 0 4.5" size="0.04"/>
  </worldbody>
  <actuator>
    <motor name="torque" joint="elbow" gear="1" ctrllimited="true" ctrlrange="-4 4"/>
  </actuator>
</mujoco>
