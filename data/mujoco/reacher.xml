<!-- SPDX-License-Identifier: MIT -->
<!-- Reacher (docs/mujoco.md#reacher): a planar 2-joint arm (two 0.1-m links) in the xy plane,
     hinges about z, and a target that two unactuated slide joints place (their positions are
     the target's coordinates, drawn at each reset); no gravity. -->
<mujoco model="reacher">
  <compiler angle="radian"/>
  <option timestep="0.005" gravity="0 0 0" integrator="RK4"/>
  <worldbody>
    <body name="upper" pos="0 0 0">
      <joint name="shoulder" type="hinge" axis="0 0 1" damping="0.01"/>
      <inertial pos="0.05 0 0" mass="0.1" diaginertia="1e-5 1e-4 1e-4"/>
      <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01" contype="0" conaffinity="0"/>
      <body name="lower" pos="0.1 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1" damping="0.01"/>
        <inertial pos="0.05 0 0" mass="0.1" diaginertia="1e-5 1e-4 1e-4"/>
        <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01" contype="0" conaffinity="0"/>
        <site name="fingertip" pos="0.1 0 0" size="0.01"/>
      </body>
    </body>
    <body name="target" pos="0 0 0">
      <joint name="target_x" type="slide" axis="1 0 0" damping="1"/>
      <joint name="target_y" type="slide" axis="0 1 0" damping="1"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
      <geom type="sphere" size="0.01" contype="0" conaffinity="0"/>
      <site name="target" pos="0 0 0" size="0.01"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="shoulder" joint="shoulder" gear="0.05" ctrllimited="true" ctrlrange="-1 1"/>
    <motor name="elbow" joint="elbow" gear="0.05" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
