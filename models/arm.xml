<!--
  The two-link planar arm of Section 5 of "Design of Intelligent Hybrid Force
  and Position Control of Robot Manipulator", on its own (Pinocchio reads this
  file; scene.xml adds the world around it).

  Plane: world x is the paper's x1 (wall normal), world z is x2 (vertical);
  gravity acts along -z. Hinge axes point along -y so that a positive joint
  angle lifts the arm. Each link's mass is a point at its distal end (the
  model of the paper's reference [15]); the rotational inertia about that
  point is negligible (1e-6 kg m^2, needed by MuJoCo only to be non-zero).
  Joint damping is the paper's viscous friction, unknown to the controller.
-->
<mujoco model="hfpc_two_link_arm">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" gravity="0 0 -9.8" integrator="Euler"/>

  <default>
    <default class="arm">
      <joint type="hinge" axis="0 -1 0" damping="0" armature="0"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom contype="0" conaffinity="0" group="3" density="0"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="link" rgba="0.85 0.55 0.15 1"/>
    <material name="joint" rgba="0.25 0.25 0.3 1"/>
    <material name="tip" rgba="0.8 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <body name="link1" childclass="arm">
      <inertial pos="0.432 0 0" mass="15.61" diaginertia="1e-6 1e-6 1e-6"/>
      <joint name="joint1" damping="5.3"/>
      <geom name="base" class="visual" type="cylinder" fromto="0 0.05 0 0 -0.05 0" size="0.04"
        material="joint"/>
      <geom name="link1" class="visual" type="capsule" fromto="0 0 0 0.432 0 0" size="0.02"
        material="link"/>
      <body name="link2" pos="0.432 0 0">
        <inertial pos="0.432 0 0" mass="11.36" diaginertia="1e-6 1e-6 1e-6"/>
        <joint name="joint2" damping="2.4"/>
        <geom name="elbow" class="visual" type="cylinder" fromto="0 0.04 0 0 -0.04 0" size="0.03"
          material="joint"/>
        <geom name="link2" class="visual" type="capsule" fromto="0 0 0 0.432 0 0" size="0.016"
          material="link"/>
        <geom name="tip" class="collision" type="sphere" pos="0.432 0 0" size="0.01"
          material="tip"/>
        <site name="tip" pos="0.432 0 0" size="0.005"/>
        <!-- Encloses the tip sphere and its contact point for the touch sensor. -->
        <site name="tip_touch" type="sphere" pos="0.432 0 0" size="0.03" rgba="0 1 0 0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="joint1" joint="joint1" gear="1" ctrllimited="false"/>
    <motor name="joint2" joint="joint2" gear="1" ctrllimited="false"/>
  </actuator>

  <sensor>
    <touch name="tip_force" site="tip_touch"/>
    <framepos name="tip_pos" objtype="site" objname="tip"/>
  </sensor>

  <keyframe>
    <!-- At rest, tip on the wall at x1 = 0.61 m, x2 = 0 (elbow down). -->
    <key name="home" qpos="-0.786936 1.573872"/>
  </keyframe>
</mujoco>
