<!-- Included by features_arm.xml: default classes (joint armature and damping, geom densities). -->
<mujoco>
  <default>
    <joint damping="0.3" armature="0.02"/>
    <geom type="capsule" size="0.03" density="2500"/>
    <default class="link">
      <geom size="0.025" density="1200"/>
    </default>
  </default>
</mujoco>
