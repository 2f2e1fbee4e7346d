<!--
  Cubic payload container (paper Sec. 5). Side 0.5 m, neutrally buoyant and
  bottom-heavy: the COG sits 0.1 m below the geometric centre (= the COB), which
  gives a righting moment. The DNV cube added mass (C_A = 0.67, rho a^3) is folded
  into the body mass. Sources in models/README.md; lfmujoco.scene writes the
  values of lfmujoco/params.py onto these elements.
-->
<mujoco model="payload">
  <asset>
    <material name="container" specular="0.3" shininess="0.3"/>
  </asset>
  <default>
    <default class="payload">
      <geom type="box" contype="2" conaffinity="3" condim="3" mass="0" rgba="0.85 0.15 0.15 1" material="container"/>
      <site group="4" size="0.03"/>
      <default class="padeye">
        <site group="1" size="0.04" rgba="1 0.3 0 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="container" childclass="payload">
      <!-- dry mass 128.125 kg + added mass 0.67 * 128.125 kg = 213.97 kg at the COG;
           inertia of the dry cube m a^2 / 6 about the COG. -->
      <inertial pos="0 0 -0.1" mass="213.96875" diaginertia="5.33854 5.33854 5.33854"/>
      <geom name="box" size="0.25 0.25 0.25"/>
      <site name="cob" pos="0 0 0"/>
      <!-- A camera that follows the payload (fixed orientation), the "payload" view. -->
      <camera name="view" mode="track" pos="-2.5 -4.5 1.2" xyaxes="0.874 -0.486 0 0.15 0.27 0.951"/>
      <!-- One padeye per cable at the top-face centre: with the paper's 3 m
           cables at 45 deg from hull centres 4.24 m apart, the cables meet over
           the payload centre (Sec. 5). The scene adds more for more hulls. -->
      <site name="padeye0" class="padeye" pos="0 0 0.25"/>
      <site name="padeye1" class="padeye" pos="0 0 0.25"/>
    </body>
  </worldbody>

  <sensor>
    <framepos name="position" objtype="site" objname="cob"/>
    <framequat name="orientation" objtype="site" objname="cob"/>
    <velocimeter name="linear_velocity" site="cob"/>
    <gyro name="angular_velocity" site="cob"/>
  </sensor>
</mujoco>
