<!--
  Pneumatic-suspension test rig (J. Wang, Iowa State University, 2012, thesis §4.2.1).

  SI units throughout (m, kg, s, N). Joint coordinates are zero at the nominal
  (static-equilibrium) position, so qpos = (Xs, Xd) directly:
    shaker  : table (base) displacement Xd, positive up
    carrier : sprung-mass displacement Xs, positive up
  The fixed tendon "stroke" has length Xr = Xs - Xd (air-spring extension
  positive, thesis §2.1.4); its limits are the air spring's +-2 in stroke
  (the bump stops) and its damping is the bag's viscous loss.
  The actuator "air_spring" applies the air-spring force along that tendon:
  ctrl = F = (Ps - Pa) * Aeff(Xr) in N, positive pushing carrier up and table
  down. The package `twin` sets it every physics step from its thermodynamic
  model; the keyframe "home" holds it at the static value m_s * g.
  The actuator "shaker" is the servo-hydraulic cylinder with its position
  loop: force = kp * (ctrl - Xd) - kv * dXd/dt, clipped to the cylinder's
  force limit (kp = kv * 2 pi * 20 Hz); ctrl is the commanded position plus the
  offset that holds the static load (twin.shaker).
-->
<mujoco model="pneumatic_suspension_rig">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 -9.80665"/>

  <default>
    <default class="rig">
      <geom contype="0" conaffinity="0" group="1"/>
      <default class="frame">
        <geom type="box" rgba="0.35 0.37 0.40 1"/>
      </default>
      <default class="guide">
        <geom type="cylinder" size="0.019" rgba="0.80 0.82 0.85 1"/>
      </default>
      <default class="steel_plate">
        <geom type="box" rgba="0.45 0.47 0.52 1"/>
      </default>
      <default class="bellows">
        <geom type="cylinder" rgba="0.12 0.12 0.12 1"/>
      </default>
      <default class="pneumatic">
        <geom rgba="0.85 0.85 0.80 1"/>
      </default>
      <default class="slide_z">
        <joint type="slide" axis="0 0 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="1.5 -2 3" dir="-0.5 0.7 -1"/>

    <!-- Rig frame: base plate, shaker housing, two vertical guides, crown. -->
    <body name="frame" childclass="rig">
      <geom name="base_plate" class="frame" pos="0 0 0.02" size="0.6 0.45 0.02"/>
      <geom name="shaker_housing" type="cylinder" pos="0 0 0.23" size="0.09 0.19" rgba="0.15 0.30 0.60 1"/>
      <geom name="guide_left" class="guide" fromto="-0.35 0 0.04 -0.35 0 1.25"/>
      <geom name="guide_right" class="guide" fromto="0.35 0 0.04 0.35 0 1.25"/>
      <geom name="crown" class="frame" pos="0 0 1.27" size="0.40 0.06 0.02"/>
      <!-- Pipe (47 in PVC, 9.5 mm bore), valve and 5 gal accumulator. -->
      <geom name="pipe_spring_side" class="pneumatic" type="capsule" size="0.008" fromto="0.10 0.12 0.53 0.55 0.12 0.53"/>
      <geom name="valve" type="box" pos="0.60 0.12 0.53" size="0.05 0.035 0.04" rgba="0.75 0.55 0.10 1"/>
      <geom name="pipe_accumulator_side" class="pneumatic" type="capsule" size="0.008" fromto="0.65 0.12 0.53 0.90 0.12 0.53"/>
      <geom name="pipe_riser" class="pneumatic" type="capsule" size="0.008" fromto="0.90 0.12 0.53 0.90 0.12 0.36"/>
      <geom name="accumulator" type="cylinder" pos="0.90 0.12 0.20" size="0.14 0.155" rgba="0.70 0.10 0.10 1"/>
    </body>

    <!-- Shaker table (base). Mass: platen + rod, assumed. -->
    <body name="table" pos="0 0 0.475" childclass="rig">
      <joint name="shaker" class="slide_z" range="-0.15 0.15" armature="0"/>
      <inertial pos="0 0 0" mass="45" diaginertia="0.609 0.947 1.54"/>
      <geom name="table_platen" type="box" size="0.25 0.20 0.025" rgba="0.25 0.45 0.70 1"/>
      <geom name="piston_rod" type="cylinder" pos="0 0 -0.12" size="0.025 0.10" rgba="0.80 0.82 0.85 1"/>
      <geom name="spring_piston" class="bellows" pos="0 0 0.060" size="0.050 0.035"/>
    </body>

    <!-- Carrier with steel dead-weight plates: m_s = 229.6 kg (thesis Table 3.1). -->
    <body name="carrier" pos="0 0 0.6216" childclass="rig">
      <!-- Guide-bearing dry friction. solreffriction at twice the 0.5 ms step: MuJoCo's default (0.02 s)
           lets a carrier that should stick creep towards equilibrium at ~0.4 mm/s. -->
      <joint name="carrier" class="slide_z" range="-0.25 0.25" frictionloss="6" solreffriction="0.001 1"/>
      <inertial pos="0 0 0.10" mass="229.6" diaginertia="5.98 8.08 11.67"/>
      <geom name="bead_plate" type="cylinder" pos="0 0 -0.012" size="0.07 0.008" rgba="0.3 0.3 0.3 1"/>
      <geom name="spring_bag" class="bellows" pos="0 0 -0.045" size="0.086 0.030"/>
      <geom name="carrier_frame" class="frame" pos="0 0 0.01" size="0.40 0.22 0.012"/>
      <geom name="plate_1" class="steel_plate" pos="0 0 0.050" size="0.28 0.20 0.028"/>
      <geom name="plate_2" class="steel_plate" pos="0 0 0.110" size="0.28 0.20 0.028"/>
      <geom name="plate_3" class="steel_plate" pos="0 0 0.170" size="0.28 0.20 0.028"/>
      <geom name="pillow_block_left" type="box" pos="-0.35 0 0.03" size="0.04 0.04 0.05" rgba="0.2 0.2 0.2 1"/>
      <geom name="pillow_block_right" type="box" pos="0.35 0 0.03" size="0.04 0.04 0.05" rgba="0.2 0.2 0.2 1"/>
    </body>
  </worldbody>

  <tendon>
    <!-- Xr = Xs - Xd; limits are the +-2 in stroke (bump stops); bag damping and hysteresis (stiff, as the guides'). -->
    <fixed name="stroke" range="-0.0508 0.0508" damping="186" frictionloss="12" solreffriction="0.001 1" solreflimit="0.001 1" solimplimit="0.95 0.99 0.001">
      <joint joint="carrier" coef="1"/>
      <joint joint="shaker" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <motor name="air_spring" tendon="stroke" gear="1"/>
    <general name="shaker" joint="shaker" gaintype="fixed" biastype="affine" gainprm="25132741" biasprm="0 -25132741 -200000" forcerange="-20000 20000" ctrlrange="-1 1"/>
  </actuator>

  <keyframe>
    <!-- Static equilibrium at nominal height: spring force = m_s * g. -->
    <key name="home" qpos="0 0" qvel="0 0" ctrl="2251.607 0.000107147"/>
  </keyframe>
</mujoco>
