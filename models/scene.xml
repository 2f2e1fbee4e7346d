<!--
  The world the hulls and payload are attached into (lfmujoco.scene): seabed,
  lights, cameras, water colour. No bodies of its own. Physics options that
  matter: no MuJoCo fluid model (density = viscosity = 0) because lfmujoco.hydro
  applies the hydrodynamics; `wind` is the sea current, the single source of
  truth read by lfmujoco.hydro.
-->
<mujoco model="lfmujoco">
  <option timestep="0.01" integrator="implicitfast" density="0" viscosity="0" wind="0 0 0"/>
  <visual>
    <global offwidth="1920" offheight="1080" azimuth="-120" elevation="-20"/>
    <headlight ambient="0.35 0.4 0.45" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <map fogstart="15" fogend="80" znear="0.05" zfar="300"/>
    <rgba fog="0.05 0.25 0.35 1" haze="0.1 0.35 0.45 1"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.1 0.4 0.55" rgb2="0.0 0.05 0.1" width="256" height="256"/>
    <texture name="seabed" type="2d" builtin="checker" rgb1="0.45 0.42 0.33" rgb2="0.38 0.36 0.28" width="512" height="512" mark="edge" markrgb="0.3 0.3 0.25"/>
    <material name="seabed" texture="seabed" texrepeat="40 40" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 30" dir="0.2 0.1 -1" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <!-- A seabed well below the operating depth (hulls fly at z = 0). -->
    <geom name="seabed" type="plane" pos="0 0 -20" size="200 200 0.1" material="seabed" contype="2" conaffinity="3" condim="3"/>
    <!-- Both cameras follow the centre of mass of all bodies: the formation. -->
    <camera name="tracking" mode="trackcom" pos="-9 -9 6" xyaxes="0.7071 -0.7071 0 0.30 0.30 0.905"/>
    <camera name="top" mode="trackcom" pos="0 0 22" xyaxes="1 0 0 0 1 0"/>
  </worldbody>
</mujoco>
