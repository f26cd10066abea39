<!-- SPDX-License-Identifier: MIT -->
<!-- Cart-pole (docs/mujoco.md#cart-pole): a 1-kg cart on a rail along x and a 1-m, 0.1-kg pole
     (uniform, its centre 0.5 m up) on a hinge about y; qpos 0 of the hinge is upright. The
     classic dynamics of Barto, Sutton & Anderson, simulated by MuJoCo. -->
<mujoco model="cartpole">
  <compiler angle="radian"/>
  <option timestep="0.005" gravity="0 0 -9.81" integrator="RK4"/>
  <worldbody>
    <geom name="rail" type="capsule" fromto="-2.5 0 0 2.5 0 0" size="0.01" contype="0" conaffinity="0"/>
    <body name="cart" pos="0 0 0">
      <joint name="slider" type="slide" axis="1 0 0" damping="0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      <geom type="box" size="0.1 0.05 0.05" contype="0" conaffinity="0"/>
      <body name="pole" pos="0 0 0">
        <joint name="hinge" type="hinge" axis="0 1 0" damping="0"/>
        <inertial pos="0 0 0.5" mass="0.1" diaginertia="0.008333 0.008333 1e-5"/>
        <geom type="capsule" fromto="0 0 0 0 0 1" size="0.02" contype="0" conaffinity="0"/>
        <site name="tip" pos="0 0 1" size="0.03"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="force" joint="slider" gear="1" ctrllimited="true" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
