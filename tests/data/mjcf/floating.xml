<!-- symosc test robot (MJCF): a floating base (free joint) with a ball joint, anchored and
     ref-offset hinges, armature and non-default gravity, next to a free object. -->
<mujoco model="floating">
  <compiler angle="radian"/>
  <option gravity="0 0.5 -3"/>
  <default>
    <geom type="capsule" size="0.03" density="1000"/>
  </default>
  <worldbody>
    <body name="box" pos="1 0 0.5">
      <freejoint name="box"/>
      <geom type="box" size="0.05 0.05 0.05" density="300"/>
    </body>
    <body name="torso" pos="0 0 1" quat="0.98 0.1 0.15 0.05">
      <freejoint name="root"/>
      <geom type="box" size="0.2 0.1 0.1"/>
      <body name="neck" pos="0 0 0.15">
        <joint name="neck" type="ball" pos="0 0 -0.03" armature="0.02"/>
        <geom fromto="0 0 0 0 0 0.1"/>
        <site name="head" pos="0 0 0.12"/>
      </body>
      <body name="arm" pos="0.2 0 0" euler="0 0.3 0">
        <joint name="arm" type="hinge" axis="0 1 0" pos="-0.02 0 0" ref="0.4" armature="0.1"/>
        <geom fromto="0 0 0 0.3 0 0"/>
        <body name="hand" pos="0.3 0 0">
          <joint name="hand" type="hinge" axis="0 0.6 0.8" range="-1 1" ref="-0.2"/>
          <geom fromto="0 0 0 0.1 0 0"/>
          <site name="palm" pos="0.1 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
