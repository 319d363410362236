<!--
  Arena for the cooperative-control scenarios: a 200 m x 200 m floor, sky, lights and an
  `overview` camera. Robots are attached by coopmj/plants/scene.py (MjSpec), one copy of
  diffdrive.xml per robot; this file's <option> and <visual> are the scene's.
-->
<mujoco model="arena">
  <!-- dt = 2 ms: contacts need a time constant of at least 2 dt (MuJoCo raises a smaller
       one to 2 dt); the wheels' is exactly that, 0.004 s (diffdrive.xml, docs/contact.md),
       so a different physics_dt changes their creep with it. implicitfast is MuJoCo's
       recommended integrator and is stable for the stiff contact/actuator dynamics.
       Elliptic cones with impratio > 1 make friction stiffer than normal forces: with the
       wheels' 0.004 s, the creep on a 4 m circle at 1 m/s is 0.48 mm/s against 0.53 mm/s
       with impratio 1 (1.0 against 3.1 mm/s in the push test at the old 0.02 s). -->
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <statistic center="0 0 0.5" extent="8"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="90" elevation="-35"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <quality shadowsize="4096"/>
    <map znear="0.01" zfar="500"/>
    <rgba haze="0.15 0.25 0.35 1"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0"
             width="512" height="3072"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.15 0.2"
             mark="edge" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <!-- texrepeat over the 200 m plane: one checker square per metre. -->
    <material name="grid" texture="grid" texrepeat="100 100" reflectance="0.15"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 20" dir="0.3 0.4 -1" diffuse="0.6 0.6 0.6"
           castshadow="true"/>
    <light name="fill" directional="true" pos="0 0 20" dir="-0.3 -0.2 -1"
           diffuse="0.25 0.25 0.25" castshadow="false"/>
    <!-- The wheels' contact class has priority over the floor, so wheel-floor pairs take
         the wheel's parameters (diffdrive.xml); these apply to a chassis that touches
         down. condim 3: no torsional/rolling friction. -->
    <geom name="floor" type="plane" size="100 100 0.1" material="grid" condim="3"
          friction="1 0.005 0.0001" contype="1" conaffinity="1"/>
    <!-- Looks at the paper-scaled circle (radius 4 m around the origin) from the south. -->
    <camera name="overview" pos="0 -11 9" xyaxes="1 0 0 0 0.63 0.777" fovy="50"/>
  </worldbody>
</mujoco>
