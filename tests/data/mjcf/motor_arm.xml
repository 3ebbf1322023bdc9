<!-- symosc test robot (MJCF): a 4-DOF arm driven by geared torque motors, as a user's own
     model: rotor armature, joint damping, motors with gear != 1 and ctrlrange (the torque
     limits are gear x ctrlrange), joint limits, gravity, and a free box on the floor that is
     not the robot (it can touch the arm only with contacts enabled). -->
<mujoco model="motor_arm">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="0.004" integrator="implicitfast"/>
  <default>
    <joint armature="0.02" damping="0.5" limited="true"/>
    <geom type="capsule" size="0.04" density="1200" contype="1" conaffinity="1"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <body name="base" pos="0 0 0.05">
      <geom type="cylinder" size="0.08 0.05"/>
      <body name="turret" pos="0 0 0.05">
        <joint name="yaw" axis="0 0 1" range="-3 3" armature="0.05" damping="1.0"/>
        <geom fromto="0 0 0 0 0 0.25"/>
        <body name="upper" pos="0 0 0.25">
          <joint name="shoulder" axis="0 1 0" range="-2 2" armature="0.05" damping="1.0"/>
          <geom fromto="0 0 0 0.35 0 0"/>
          <body name="fore" pos="0.35 0 0">
            <joint name="elbow" axis="0 1 0" range="-2.5 2.5"/>
            <geom fromto="0 0 0 0.3 0 0" size="0.03"/>
            <body name="hand" pos="0.3 0 0">
              <joint name="wrist" axis="0 1 0" range="-2 2" armature="0.005" damping="0.1"/>
              <geom fromto="0 0 0 0.1 0 0" size="0.025"/>
              <site name="tool" pos="0.12 0 0"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="box" pos="0.5 0.3 0.05">
      <freejoint name="box_free"/>
      <geom type="box" size="0.05 0.05 0.05" density="500"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="yaw_motor" joint="yaw" gear="60"/>
    <motor name="shoulder_motor" joint="shoulder" gear="80"/>
    <motor name="elbow_motor" joint="elbow" gear="40"/>
    <motor name="wrist_motor" joint="wrist" gear="10" ctrlrange="-0.8 1.2"/>
  </actuator>
</mujoco>
