<!-- symosc test robot (MJCF): MuJoCo features the loader must take from the compiled model.
     Angles in degrees; inertia from geoms with densities from default classes (included);
     non-default gravity; joint ref offsets and anchors; three joints in one body; joints
     named like their bodies; a site named like a body; a welded end body; an extra free
     body and a slide-jointed target that are not the robot. -->
<mujoco model="features_arm">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option gravity="0.6 -1.2 -7.5"/>
  <include file="features_defaults.xml"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <body name="base" pos="0 0 0.1">
      <geom type="cylinder" size="0.06 0.02"/>
      <body name="shoulder" pos="0 0 0.05" euler="0 0 30">
        <joint name="shoulder" type="hinge" axis="0 0 1" ref="20" range="-150 150" armature="0.05"/>
        <geom class="link" fromto="0 0 0 0 0 0.3"/>
        <body name="upper" pos="0 0 0.3" euler="10 0 0">
          <joint name="elbow_pitch" type="hinge" axis="0 1 0" pos="0 0 -0.02"/>
          <joint name="elbow_roll" type="hinge" axis="1 0 1" pos="0.03 0 0.01" ref="-35" actuatorfrcrange="-3 3"/>
          <joint name="elbow_slide" type="slide" axis="0 0.6 0.8" ref="0.02" range="-0.1 0.1"/>
          <geom class="link" fromto="0 0 0 0.25 0 0"/>
          <include file="features_wrist.xml"/>
        </body>
      </body>
    </body>
    <body name="ball" pos="0.5 0.3 0.2">
      <freejoint name="ball_free"/>
      <geom type="sphere" size="0.04" density="800"/>
      <site name="ball_marker"/>
    </body>
    <body name="target" pos="0.4 -0.2 0.1">
      <joint name="target_x" type="slide" axis="1 0 0"/>
      <geom type="box" size="0.02 0.02 0.02" mass="0.1"/>
      <site name="target"/>
    </body>
  </worldbody>
  <actuator>
    <motor joint="shoulder" gear="50" ctrlrange="-1 1"/>
    <motor joint="elbow_pitch" gear="2" ctrlrange="-10 10" forcerange="-5 5"/>
    <motor joint="elbow_roll" ctrlrange="-5 5"/>
    <motor joint="elbow_slide" ctrlrange="-2 5"/>
  </actuator>
</mujoco>
