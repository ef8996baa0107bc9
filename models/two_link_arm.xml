<!-- Two-link planar arm of Busoniu et al. (FUZZ-IEEE 2007), Table I.
     Both hinges turn about the vertical z axis, so the arm moves in the horizontal plane and
     gravity exerts no torque on it (G = 0 in eq. 10). Each link's inertial frame sits at its
     centre of mass, 0.2 m from its joint; the z entry of diaginertia is Table I's moment about
     the centre of mass (the x and y entries do not enter planar motion). Joint damping is
     Table I's viscous friction b1, b2. No contacts, no armature, no joint limits: the joint
     angles live on the circle. -->
<mujoco model="two_link_arm">
  <!-- Ts = 0.05 s = 5 RK4 substeps of 0.01 s, the authors' toolbox integration; see README for
       the measured error against the analytic ODE. -->
  <option timestep="0.01" integrator="RK4">
    <!-- The arm has no contacts, joint limits or equality constraints, so the constraint
         stage only costs time: off, it changes no bit of a step (tested) and makes building
         the fuzzy model faster (the benchmark's build figure). -->
    <flag contact="disable" constraint="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <!-- Software EGL renders several times faster without multisampling, shadows and
         reflections, so videos use 2x MSAA (the benchmark reports frames per second). -->
    <quality shadowsize="0" offsamples="2"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.16 0.18 0.21" rgb2="0.21 0.23 0.27"
             width="512" height="512" mark="edge" markrgb="0.3 0.32 0.36"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <material name="upper_arm" rgba="0.15 0.45 0.85 1"/>
    <material name="forearm" rgba="0.95 0.55 0.1 1"/>
    <material name="joint" rgba="0.85 0.85 0.85 1"/>
    <material name="goal" rgba="0.2 0.85 0.3 0.35"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0"/>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" size="1.6 1.6 0.01" pos="0 0 -0.05" material="floor"/>
    <!-- The goal posture a = 0: both links stretched along +x. A ghost, for videos only,
         below and wider than the links so that it stays visible when the arm is on it. -->
    <geom name="goal_posture" type="capsule" fromto="0 0 -0.03 0.8 0 -0.03" size="0.04" material="goal"/>
    <site name="goal_tip" pos="0.8 0 0" size="0.03" rgba="0.2 0.85 0.3 0.6"/>
    <camera name="top" pos="0 0 2.05" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <camera name="angled" pos="0 -1.25 1.3" xyaxes="1 0 0 0 0.72 0.69" fovy="55"/>

    <body name="upper_arm" pos="0 0 0">
      <joint name="shoulder" type="hinge" axis="0 0 1" damping="0.08"/>
      <inertial pos="0.2 0 0" mass="1.25" diaginertia="0.001 0.066 0.066"/>
      <geom name="shoulder_cap" type="cylinder" fromto="0 0 -0.02 0 0 0.02" size="0.035" material="joint"/>
      <geom name="upper_arm" type="capsule" fromto="0 0 0 0.4 0 0" size="0.025" material="upper_arm"/>
      <site name="elbow" pos="0.4 0 0" size="0.01"/>

      <body name="forearm" pos="0.4 0 0">
        <joint name="elbow" type="hinge" axis="0 0 1" damping="0.02"/>
        <inertial pos="0.2 0 0" mass="0.8" diaginertia="0.001 0.043 0.043"/>
        <geom name="elbow_cap" type="cylinder" fromto="0 0 -0.02 0 0 0.02" size="0.03" material="joint"/>
        <geom name="forearm" type="capsule" fromto="0 0 0 0.4 0 0" size="0.02" material="forearm"/>
        <site name="tip" pos="0.4 0 0" size="0.02" rgba="0.95 0.95 0.2 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="shoulder" joint="shoulder" gear="1" ctrllimited="true" ctrlrange="-1.5 1.5"/>
    <motor name="elbow" joint="elbow" gear="1" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
