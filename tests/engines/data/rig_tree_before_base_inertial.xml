<!--
  Reduced tree rig of the sloshing-impact model (paper Fig. 2), with no constraint.

  The tank is a point mass (M - m) at the tip of one rod; the pendulum (bob m at distance l)
  hangs from that tip. MuJoCo's world frame: x lateral, z up, the rig moves in the x-z plane.
  The rod hinge turns about +y (phi > 0 moves the tip to +x); the pendulum hinge turns about -y
  relative to the rod, so the paper's absolute angle is theta = q_pendulum - q_rod.
  The rod's own (small) mass sits on its hinge axis: mass off the axis would add a gravity
  torque that eq. (9) does not have. Nominal values below are what the engine builds for the
  paper's default set on the scale M = 2 kg, L = 1 m, g = 9.81 m/s^2: the small inertias the
  bodies need (rod and tank 5e-9 each, together the rod's 1e-8 kg m^2; pendulum 1e-8 kg m^2),
  the default timestep (1 ms) and the walls drawn at +-theta0; opened on its own (MuJoCo's
  viewer, another engine) the file is the system the engine runs (tests/engines/test_models.py).
  sloshval.engines.mujoco.model applies any other set through MjSpec.

  The wall law (eqs. 2-3) is declared in <custom>: sloshval_wall = (b, n, theta0, d, p) and
  sloshval_theta names the joints and coefficients of theta; MuJoCo itself does not read them.
-->
<mujoco model="sloshval_rig_tree">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <custom>
    <numeric name="sloshval_wall" data="0.981 6 0.1 0 0"/>
    <text name="sloshval_theta" data="pendulum:1 rod:-1"/>
    <text name="sloshval_rig" data="tree"/>
  </custom>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
    <default class="wall">
      <geom type="box" contype="0" conaffinity="0" group="2" density="0" rgba="0.8 0.3 0.2 0.6"/>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0">
      <geom name="base" class="visual" type="box" size="0.15 0.05 0.02" pos="0 0 -0.02" rgba="0.4 0.4 0.4 1"/>
      <body name="rod" pos="0 0 0">
        <joint name="rod" type="hinge" axis="0 1 0" stiffness="58.86" damping="0"/>
        <inertial pos="0 0 0" mass="0.001" diaginertia="5e-9 5e-9 5e-9"/>
        <geom name="rod" class="visual" type="capsule" fromto="0 0 0 0 0 1" size="0.01" rgba="0.6 0.6 0.7 1"/>
        <body name="tank" pos="0 0 1">
          <inertial pos="0 0 0" mass="1" diaginertia="5e-9 5e-9 5e-9"/>
          <geom name="tank" class="visual" type="sphere" size="0.04" rgba="0.3 0.5 0.8 0.8"/>
          <geom name="wall_left" class="wall" size="0.005 0.06 0.075" pos="-0.055916708323414076 0 -0.4975020826390129"/>
          <geom name="wall_right" class="wall" size="0.005 0.06 0.075" pos="0.055916708323414076 0 -0.4975020826390129"/>
          <site name="pivot" pos="0 0 0" size="0.01"/>
          <body name="pendulum" pos="0 0 0">
            <joint name="pendulum" type="hinge" axis="0 -1 0"/>
            <inertial pos="0 0 -0.5" mass="1" diaginertia="1e-8 1e-8 1e-8"/>
            <geom name="pendulum_arm" class="visual" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.004" rgba="0.7 0.7 0.7 1"/>
            <geom name="bob" class="visual" type="sphere" size="0.02" pos="0 0 -0.5" rgba="0.1 0.4 0.9 1"/>
            <site name="bob" pos="0 0 -0.5" size="0.005"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
