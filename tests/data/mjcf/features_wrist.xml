<!-- Included by features_arm.xml inside body "upper": the wrist, a welded flange and the tool site. -->
<mujoco>
  <body name="wrist" pos="0.25 0 0" quat="0.92388 0 0.38268 0">
    <joint name="wrist" type="hinge" axis="0 0 1" pos="0 0.01 0" ref="15" armature="0.01"/>
    <geom fromto="0 0 0 0 0 0.08" size="0.02"/>
    <body name="flange" pos="0 0 0.1" euler="0 0 45">
      <inertial pos="0.01 0 0.02" mass="0.3" fullinertia="0.001 0.0012 0.0008 0.0001 -0.00005 0.00002"/>
      <site name="tool" pos="0 0 0.05" euler="20 0 0"/>
    </body>
  </body>
</mujoco>
