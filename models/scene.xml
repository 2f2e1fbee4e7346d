<!--
  The world the hulls and payload are attached into (lfmujoco.scene): seabed, water,
  lights, cameras. No bodies of its own. Physics options that matter: no MuJoCo
  fluid model (density = viscosity = 0) because lfmujoco's passive-force callback
  applies the hydrodynamics; `wind` is the sea current, the single source of truth
  the callback reads.

  The look: water colour and fog that deepen with distance (fog from 12 m to 70 m in
  the water's own blue-green, a dark-to-light gradient above), a sand seabed 20 m
  below the operating depth with a 1 m grid (its squares are 1 m), and a light from
  above that shades the hulls' faces.
-->
<mujoco model="lfmujoco">
  <option timestep="0.01" integrator="implicitfast" density="0" viscosity="0" wind="0 0 0"/>
  <visual>
    <global offwidth="1920" offheight="1080" azimuth="-120" elevation="-20"/>
    <headlight ambient="0.25 0.32 0.36" diffuse="0.35 0.4 0.42" specular="0.05 0.05 0.05"/>
    <!-- fog and clip planes are fractions of the extent, fixed here at 10 m: fog from
         12 m to 70 m, clipping from 0.1 m to 300 m -->
    <map fogstart="1.2" fogend="7.0" znear="0.01" zfar="30"/>
    <rgba fog="0.02 0.22 0.30 1" haze="0.05 0.30 0.38 1"/>
    <quality shadowsize="2048"/>
  </visual>

  <statistic extent="10" center="0 0 -2"/>

  <asset>
    <texture name="water" type="skybox" builtin="gradient" rgb1="0.05 0.35 0.45" rgb2="0.0 0.04 0.08" width="256" height="256"/>
    <!-- 2 x 2 squares per tile, 2 m tiles: a 1 m grid, marked at every edge -->
    <texture name="seabed" type="2d" builtin="checker" rgb1="0.52 0.50 0.38" rgb2="0.46 0.45 0.34" width="256" height="256" mark="edge" markrgb="0.30 0.27 0.20"/>
    <material name="seabed" texture="seabed" texrepeat="200 200" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 30" dir="0.3 0.2 -1" diffuse="0.75 0.8 0.8" specular="0.2 0.2 0.2" castshadow="false"/>
    <!-- A seabed well below the operating depth (hulls fly at z = 0). The plane's third
         size is only the spacing of the grid it is drawn with (its 1 m squares are the
         texture's): 10 m, 40 x 40 quads. At 0.1 m MuJoCo drew its most, 200 x 200, which
         cost a software renderer (llvmpipe) about 10 ms a frame for the same picture
         (at most one level of one channel in 0.05 % of the pixels differs). -->
    <geom name="seabed" type="plane" pos="0 0 -20" size="200 200 10" material="seabed" contype="2" conaffinity="3" condim="3"/>
    <!-- The cameras follow the centre of mass of all bodies: the formation. -->
    <camera name="tracking" mode="trackcom" pos="-9 -9 6" xyaxes="0.7071 -0.7071 0 0.30 0.30 0.905"/>
    <camera name="top" mode="trackcom" pos="0 0 22" xyaxes="1 0 0 0 1 0"/>
    <camera name="side" mode="trackcom" pos="0 -14 -1" xyaxes="1 0 0 0 0.07 0.998"/>
  </worldbody>
</mujoco>
