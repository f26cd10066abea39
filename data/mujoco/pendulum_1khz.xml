<!-- SPDX-License-Identifier: MIT -->
<!-- Pendulum swing-up for a 1-kHz control loop (benchmarks/mujoco/README.md): pendulum.xml
     with a 1-ms timestep, one mj_step per 1-kHz tick. A 0.5-m pole with a 1-kg mass at its tip on a
     hinge about y; qpos 0 is upright. The motor's 2 N m is less than m g l = 4.9 N m, so the
     pendulum has to swing to rise. -->
<mujoco model="pendulum">
  <compiler angle="radian"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="RK4"/>
  <worldbody>
    <body name="pole" pos="0 0 1">
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.05"/>
      <inertial pos="0 0 0.5" mass="1" diaginertia="1e-4 1e-4 1e-4"/>
      <geom type="capsule" fromto="0 0 0 0 0 0.5" size="0.02" contype="0" conaffinity="0"/>
      <site name="tip" pos="0 0 0.5" size="0.04"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="torque" joint="hinge" gear="1" ctrllimited="true" ctrlrange="-2 2"/>
  </actuator>
</mujoco>
