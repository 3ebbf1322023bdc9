<!-- Test robot in MJCF: a 3-DOF arm with explicit inertials. -->
<mujoco model="mjcf_arm">
  <compiler angle="radian"/>
  <worldbody>
    <body name="link1" pos="0 0 0.2">
      <joint name="j1" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0.1" mass="2.0" diaginertia="0.02 0.02 0.01"/>
      <body name="link2" pos="0 0 0.2" quat="0.9238795 0.3826834 0 0">
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <inertial pos="0.15 0 0" mass="1.5" diaginertia="0.005 0.02 0.02"/>
        <body name="link3" pos="0.3 0 0">
          <joint name="j3" type="hinge" axis="0 1 0"/>
          <inertial pos="0.1 0 0" mass="0.8" diaginertia="0.002 0.008 0.008"/>
          <site name="tip" pos="0.2 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
