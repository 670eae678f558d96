<!--
  A redundant planar arm for the paper's general law: the two links of Section 5 of
  "Design of Intelligent Hybrid Force and Position Control of Robot Manipulator"
  (arm.xml) with a light third link at their end, so that n = 3 joints serve the
  m = 2 task (x1, x2) and the projector H- = I - H+ H is not zero.

  Same conventions as arm.xml: world x is x1 (wall normal), world z is x2, gravity
  -z, hinge axes along -y; each link's mass a point at its distal end (rotational
  inertia 1e-6 kg m^2, for MuJoCo only); joint damping the viscous friction the
  controller does not know.

  Link 3: 4.0 kg at 0.25 m, damping 1.2 N m s/rad. Light against links 1 and 2
  (15.61 and 11.36 kg at 0.432 m), as a wrist or tool link is; heavy enough that the
  paper's literal K_d = 200 N m s/rad stays inside the sampled r-loop's limit
  K_d dt / lambda_min(M) < 2 at dt = 1 ms (lambda_min(M) along the paper's path is
  measured in docs/redundant.md), so the literal law is not ruled out by the choice
  of link. Its damping is half of joint 2's, as joint 2's is about half of joint 1's.
-->
<mujoco model="hfpc_three_link_arm">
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
    <material name="link3" rgba="0.3 0.6 0.85 1"/>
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
        <body name="link3" pos="0.432 0 0">
          <inertial pos="0.25 0 0" mass="4.0" diaginertia="1e-6 1e-6 1e-6"/>
          <joint name="joint3" damping="1.2"/>
          <geom name="wrist" class="visual" type="cylinder" fromto="0 0.035 0 0 -0.035 0" size="0.025"
            material="joint"/>
          <geom name="link3" class="visual" type="capsule" fromto="0 0 0 0.25 0 0" size="0.013"
            material="link3"/>
          <geom name="tip" class="collision" type="sphere" pos="0.25 0 0" size="0.01"
            material="tip"/>
          <site name="tip" pos="0.25 0 0" size="0.005"/>
          <!-- Encloses the tip sphere and its contact point for the touch sensor. -->
          <site name="tip_touch" type="sphere" pos="0.25 0 0" size="0.03" rgba="0 1 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="joint1" joint="joint1" gear="1" ctrllimited="false"/>
    <motor name="joint2" joint="joint2" gear="1" ctrllimited="false"/>
    <motor name="joint3" joint="joint3" gear="1" ctrllimited="false"/>
  </actuator>

  <sensor>
    <touch name="tip_force" site="tip_touch"/>
    <framepos name="tip_pos" objtype="site" objname="tip"/>
  </sensor>

  <keyframe>
    <!-- At rest, tip on the wall at x1 = 0.61 m, x2 = 0, link 3 level (pointing at the wall),
         elbow down: the posture an episode starts from (moved along the wall to x2_start). -->
    <key name="home" qpos="-1.141020895 2.282041791 -1.141020895"/>
  </keyframe>
</mujoco>
