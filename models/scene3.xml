<!--
  The world of the experiment around arm3.xml, the redundant three-link arm: the same
  world as scene.xml's (tests/test_redundant.py checks that the two differ only in the arm
  they include, their names and this comment), so that an episode on either meets the same
  wall: the compliant wall, the floor, lights and the side camera. The tip-wall contact is the explicit pair
  "tip_wall"; its solref/solimp here are placeholders: hfpc.model.plant sets
  them from the wall stiffness [N/m] and damping [N s/m].
-->
<mujoco model="hfpc_scene3">
  <include file="arm3.xml"/>

  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.1"/>
    <material name="wall" rgba="0.55 0.6 0.7 0.6"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.3 -1.5 1.5" dir="0 1 -1" directional="false" diffuse="0.8 0.8 0.8"/>
    <light name="fill" pos="0.3 1.5 1.0" dir="0 -1 -0.5" diffuse="0.3 0.3 0.3"/>
    <camera name="side" pos="0.3 -2.0 0.15" xyaxes="1 0 0 0 0 1" fovy="45"/>
    <geom name="floor" type="plane" pos="0 0 -0.9" size="2 2 0.05" material="floor"
      contype="0" conaffinity="0" group="2"/>
    <!-- Face at x = x1e + tip radius = 0.61 + 0.01: the tip point touches it at x1 = 0.61 m. -->
    <geom name="wall" type="box" pos="0.645 0 0" size="0.025 0.15 0.9" material="wall"
      contype="0" conaffinity="0" group="3"/>
    <site name="wall_face" pos="0.62 0 0" size="0.005" rgba="0 0 1 0.3"/>
  </worldbody>

  <contact>
    <!-- Frictionless (condim 1), as in the paper. solref/solimp set in code. -->
    <pair name="tip_wall" geom1="tip" geom2="wall" condim="1"/>
  </contact>
</mujoco>
