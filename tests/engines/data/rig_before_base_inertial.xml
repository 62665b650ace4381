<!--
  The rig of the paper's Fig. 2 as built: a parallelogram keeps the tank level.

  Two rods, hinged on the base, carry the tank; their torsional springs share the total
  stiffness k (k/2 each), as do their dampers (c/2 each). The tank hangs on the left rod's tip
  through the hinge `tank`, and a `connect` equality closes the right rod's tip on the tank, so
  the four bars form a parallelogram and the tank translates without turning. The pendulum
  (bob m at distance l) hangs from a pivot inside the tank; the walls at +-theta0 are drawn
  and do not collide.

  MuJoCo's world frame: x lateral, z up, the rig moves in the x-z plane. Rod hinges turn
  about +y (phi > 0 moves the tank to +x); the pendulum hinge turns about -y relative to the
  tank, so q_pendulum is the pendulum's angle against the tank walls (theta, for a level
  tank). Rod masses sit on their hinge axes (no gravity torque that eq. (9) lacks).

  solref/solimp of the connect: time constant 2 timesteps, critically damped, impedance
  0.9999: measured against the exact ODE of the rig, the constraint's error then falls as the
  time constant squared (sloshval.engines.mujoco.model sets the time constant from the timestep).
  Default-softness constraints err by about 3e-4 and a weld-closed loop tilts the tank.

  The wall law (eqs. 2-3) is declared in <custom>: sloshval_wall = (b, n, theta0, d, p) and
  sloshval_theta names the joints and coefficients of the wall angle; MuJoCo itself does not
  read them. Nominal values: what the engine builds for the paper's default set on the scale
  M = 2 kg, L = 1 m (rod inertias 5e-7 kg m^2 each, the tank a solid box of its mass, the
  pendulum 1e-8 kg m^2, timestep 0.5 ms); opened on its own the file is the system the engine
  runs (tests/engines/test_models.py).
-->
<mujoco model="sloshval_rig">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <option timestep="0.0005" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <custom>
    <numeric name="sloshval_wall" data="0.981 6 0.1 0 0"/>
    <text name="sloshval_theta" data="pendulum:1"/>
    <text name="sloshval_rig" data="parallelogram"/>
  </custom>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
    <default class="wall">
      <geom type="box" contype="0" conaffinity="0" group="2" density="0" rgba="0.8 0.3 0.2 0.6"/>
    </default>
    <default class="rod">
      <joint type="hinge" axis="0 1 0" stiffness="29.43" damping="0"/>
      <geom type="capsule" contype="0" conaffinity="0" group="1" density="0" size="0.012" rgba="0.6 0.6 0.7 1"/>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0">
      <geom name="base" class="visual" type="box" size="0.45 0.1 0.02" pos="0 0 -0.02" rgba="0.4 0.4 0.4 1"/>
    </body>
    <body name="rod_left" pos="-0.3 0 0">
      <joint name="rod_left" class="rod"/>
      <inertial pos="0 0 0" mass="0.001" diaginertia="5e-7 5e-7 5e-7"/>
      <geom name="rod_left" class="rod" fromto="0 0 0 0 0 1"/>
      <body name="tank" pos="0 0 1">
        <joint name="tank" type="hinge" axis="0 1 0"/>
        <inertial pos="0.3 0 0.3" mass="1" diaginertia="0.06 0.06 0.06"/>
        <geom name="tank_floor" class="visual" type="box" size="0.3 0.1 0.005" pos="0.3 0 0.005" rgba="0.3 0.5 0.8 0.5"/>
        <geom name="tank_side_left" class="visual" type="box" size="0.005 0.1 0.3" pos="0.005 0 0.3" rgba="0.3 0.5 0.8 0.5"/>
        <geom name="tank_side_right" class="visual" type="box" size="0.005 0.1 0.3" pos="0.595 0 0.3" rgba="0.3 0.5 0.8 0.5"/>
        <geom name="wall_left" class="wall" size="0.005 0.06 0.075" pos="0.2440832916765859 0 0.052497917360987134"/>
        <geom name="wall_right" class="wall" size="0.005 0.06 0.075" pos="0.35591670832341404 0 0.052497917360987134"/>
        <site name="tank_corner" pos="0.6 0 0" size="0.01"/>
        <site name="pivot" pos="0.3 0 0.55" size="0.01"/>
        <body name="pendulum" pos="0.3 0 0.55">
          <joint name="pendulum" type="hinge" axis="0 -1 0"/>
          <inertial pos="0 0 -0.5" mass="1" diaginertia="1e-8 1e-8 1e-8"/>
          <geom name="pendulum_arm" class="visual" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.004" rgba="0.7 0.7 0.7 1"/>
          <geom name="bob" class="visual" type="sphere" size="0.025" pos="0 0 -0.5" rgba="0.1 0.4 0.9 1"/>
          <site name="bob" pos="0 0 -0.5" size="0.005"/>
        </body>
      </body>
    </body>
    <body name="rod_right" pos="0.3 0 0">
      <joint name="rod_right" class="rod"/>
      <inertial pos="0 0 0" mass="0.001" diaginertia="5e-7 5e-7 5e-7"/>
      <geom name="rod_right" class="rod" fromto="0 0 0 0 0 1"/>
      <site name="rod_right_tip" pos="0 0 1" size="0.01"/>
    </body>
  </worldbody>

  <equality>
    <connect name="parallelogram" body1="rod_right" body2="tank" anchor="0 0 1"
             solref="0.001 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>
</mujoco>
