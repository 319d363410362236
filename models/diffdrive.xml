<!--
  Differential-drive robot of Dong & Farrell (2009), section 4.

  Body frame: origin on the axle midpoint, +x forward, +z up. The chassis' centre of mass is
  on the axle midpoint (the paper's C_j = 0). The root body `chassis` has no joint: the scene
  composer (coopmj/plants/scene.py) attaches one copy per robot and gives it a freejoint.

  Wheel radius R = 0.05 m, half axle L = 0.16 m: the Python side reads both from the compiled
  model (wheel contact sphere radius and wheel body position), so they live only here.

  Contact: collision geoms (class "collision": contype 2, conaffinity 1) touch the floor
  (contype 1, conaffinity 1) but not each other, since MuJoCo needs contype(a) &
  conaffinity(b) or contype(b) & conaffinity(a) to be nonzero; the scene composer can switch
  robot-robot collisions on. Visual-only geoms have contype = conaffinity = 0.
-->
<mujoco model="diffdrive">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
    <default class="collision">
      <geom contype="2" conaffinity="1" group="3" density="0"/>
      <!-- Wheel-floor contact (docs/contact.md). MuJoCo's friction constraint is a soft
           velocity constraint, a1 = -b v with b = 2 / (dmax timeconst), and a1 = J qacc
           leaves out the velocity-product term of the rotating contact: on a curve of
           centripetal acceleration a_c = v omega the wheels creep outward at a steady
           v_y = a_c / b = a_c dmax timeconst / 2, whatever the mass and solimp. MuJoCo's
           default 0.02 s gave 2.4 mm/s at 1 m/s on a 4 m circle, which the chained form
           reads as a lateral disturbance (centroid bias 58 mm). timeconst 0.004 s =
           2 physics steps at dt 0.002 is the stiffest MuJoCo allows (a smaller one is
           raised to 2 dt; a direct damping above 1 / dt diverges): 0.48 mm/s. Damping
           ratio 3 acts on the normal direction only (friction rows have no position
           term): normal stiffness as a 0.012 s critically damped contact, overdamped.
           With ratio 1 the wheels are so stiff (0.017 mm sink) that a chassis rocking onto
           its front caster under braking lifts a wheel off for a step (0.31 m/s slip at
           t = 0.04 s in mujoco_figure8; 0.13 m/s at ratio 2, none at 3). Sink under the
           weight: 0.12-0.20 mm for 2-6 kg (0.31-0.40 mm at 0.02 s).
           priority 1 (the floor has 0) makes the pair take the wheel's solref, solimp,
           friction and condim instead of mixing them with the floor's. condim 3: sliding
           friction mu = 1 only; torsional friction (condim 4) would brake the point
           contact's spin about the normal, i.e. the robot's yaw, and rolling friction
           (condim 6) its speed, neither of which the reduced model (6) has. -->
      <default class="wheel_contact">
        <geom type="sphere" solref="0.004 3" priority="1" condim="3" friction="1 0.005 0.0001"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="body_paint" rgba="0.15 0.45 0.85 1" specular="0.4" shininess="0.5"/>
    <material name="deck" rgba="0.85 0.85 0.88 1" specular="0.3"/>
    <material name="tyre" rgba="0.08 0.08 0.08 1" specular="0.1"/>
    <material name="hub" rgba="0.7 0.7 0.72 1" specular="0.6" shininess="0.8"/>
    <material name="nose" rgba="0.95 0.25 0.15 1"/>
    <material name="caster" rgba="0.55 0.55 0.58 1" specular="0.7" shininess="0.9"/>
  </asset>

  <worldbody>
    <body name="chassis">
      <!-- Explicit inertial: the scene composer overwrites mass and izz so that the robot's
           TOTAL mass and yaw inertia are the scenario's values. CoM on the axle midpoint. -->
      <inertial pos="0 0 0" mass="2.5" diaginertia="0.0135 0.0225 0.0340"/>

      <!-- Chassis box: bottom at z = -0.025 in the body frame, i.e. 25 mm above the floor
           when the wheels (R = 0.05) rest on it, so it touches the floor only if the robot
           tips. It is a collision geom so that such a touch is detected. -->
      <geom name="chassis_box" class="collision" type="box" size="0.16 0.12 0.04"
            pos="0 0 0.015" material="body_paint" group="1"/>
      <geom name="deck" class="visual" type="box" size="0.14 0.10 0.004" pos="0 0 0.057"
            material="deck"/>
      <!-- Front marker: a red nose and a mast at the front so heading reads at a glance. -->
      <geom name="nose" class="visual" type="box" size="0.012 0.08 0.03" pos="0.165 0 0.02"
            material="nose"/>
      <geom name="mast" class="visual" type="cylinder" size="0.015 0.03" pos="0.09 0 0.09"
            material="nose"/>

      <!-- Wheels: the hinge axis +y makes positive torque roll the robot forward (+x).
           Contact geom (named like the wheel) is a sphere of radius R: its single contact
           point lies in the wheel plane right under the axle, so the wheel rolls without
           scrubbing when the robot turns. A cylinder contact touches the floor at both rim
           edges and the edges scrub: turning in place then reached only 67 % of
           T / I_eff with a 10 mm tread and 8 % with a 30 mm one. The visible tyre is a
           cylinder (the tread half width used to tell hub from tread contacts).
           Explicit inertial of a 0.15 kg disc of radius R, 30 mm wide. -->
      <body name="wheel_right" pos="0 -0.16 0">
        <joint name="wheel_right" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.15" diaginertia="1.05e-4 1.875e-4 1.05e-4"/>
        <geom name="wheel_right" class="wheel_contact" size="0.05"/>
        <geom name="wheel_right_tyre" class="visual" type="cylinder" size="0.05 0.015"
              zaxis="0 1 0" material="tyre"/>
        <geom name="wheel_right_hub" class="visual" type="box" size="0.03 0.017 0.006"
              material="hub"/>
      </body>
      <body name="wheel_left" pos="0 0.16 0">
        <joint name="wheel_left" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.15" diaginertia="1.05e-4 1.875e-4 1.05e-4"/>
        <geom name="wheel_left" class="wheel_contact" size="0.05"/>
        <geom name="wheel_left_tyre" class="visual" type="cylinder" size="0.05 0.015"
              zaxis="0 1 0" material="tyre"/>
        <geom name="wheel_left_hub" class="visual" type="box" size="0.03 0.017 0.006"
              material="hub"/>
      </body>

      <!-- Casters: a front and a rear ball (one alone lets the robot tip, CoM being on the
           axle). priority="1" makes their condim=1 (normal force only, no friction) win
           over the floor's condim=3; without priority the pair would take the max condim
           and the max friction and the casters would drag the robot. They clear the floor
           by 1 mm when the chassis is level, so the wheels carry the weight (traction
           mu m g / 2 per wheel); touching casters took 53 % of it. The chassis rocks onto
           one of them (8 mrad) under wheel torque. -->
      <body name="caster_front" pos="0.13 0 -0.029">
        <geom name="caster_front" class="collision" type="sphere" size="0.02" mass="0.05"
              condim="1" priority="1" friction="0 0 0" material="caster" group="1"/>
      </body>
      <body name="caster_rear" pos="-0.13 0 -0.029">
        <geom name="caster_rear" class="collision" type="sphere" size="0.02" mass="0.05"
              condim="1" priority="1" friction="0 0 0" material="caster" group="1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- Torque motors, gear 1, unclamped: torque limits are applied in Python. -->
    <motor name="motor_right" joint="wheel_right" gear="1"/>
    <motor name="motor_left" joint="wheel_left" gear="1"/>
  </actuator>
</mujoco>
