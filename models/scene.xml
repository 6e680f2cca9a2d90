<!--
  peg-search scene: the iiwa 14 holding a round chamferless peg over a plate with a chamferless blind
  hole. Load it in plain MuJoCo:  python -m mujoco.viewer --mjcf models/scene.xml

  Contact settings (DESIGN.md section 3, measured on MuJoCo 4.0.1): implicitfast, elliptic cones,
  Newton, condim 3, friction 0.4, solref "0.002 1", solimp "0.95 0.99 0.0005 0.5 2". The hole is a
  ring of boxes (a convex mesh would fill it in); the peg is a convex prism mesh, not a primitive
  cylinder (whose contacts against box edges can get flipped normals in 4.0.1). Measured here: the
  native convex collision (nativeccd) also gives mesh-box contacts whose normals point into the
  plate (up to 9 N) while the peg slides over a box edge, so the scene uses libccd; multi-contact
  CCD is off too (one contact per box pair suffices for the tilt and costs a third of the time).

  The generated parts hold peg_search.geometry's output for the default SceneConfig; other geometry
  is applied from Python through MjSpec (peg_search.model.load_scene).
-->
<mujoco model="peg_search_scene">
  <include file="iiwa14.xml"/>

  <option timestep="0.001" integrator="implicitfast" cone="elliptic" solver="Newton">
    <flag nativeccd="disable" multiccd="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="1024"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.82" rgb2="0.72 0.72 0.72" width="512" height="512"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <material name="plate" rgba="0.55 0.6 0.68 1"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.8 -0.6 1.6" dir="-0.3 0.4 -1" diffuse="0.8 0.8 0.8"/>
    <light name="fill" pos="0.2 0.6 1.2" dir="0.3 -0.5 -1" diffuse="0.4 0.4 0.4"/>
    <geom name="floor" type="plane" size="2 2 0.05" material="floor" contype="0" conaffinity="0"/>
    <geom name="table" type="box" pos="0.6 0 0.0825" size="0.12 0.12 0.0825" rgba="0.35 0.3 0.25 1" contype="0" conaffinity="0"/>
    <camera name="hole_cam" pos="0.70 -0.13 0.27" mode="targetbody" target="hole"/>
    <camera name="overview" pos="1.7 -1.3 1.0" mode="targetbody" target="iiwa_link_3"/>

    <!-- {H}: the hole frame at the centre of the hole's top. -->
    <body name="hole" pos="0.6 0 0.2">
      <site name="hole_top" size="0.002" rgba="0 1 0 1" group="4"/>
      <!-- BEGIN GENERATED plate (peg_search.geometry.plate_boxes) -->
      <geom name="ring_000" type="box" pos="0.0305 0 -0.015" quat="1 0 0 0" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_001" type="box" pos="0.029913951 0.005950255 -0.015" quat="0.995184727 0 0 0.09801714" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_002" type="box" pos="0.028178326 0.011671845 -0.015" quat="0.98078528 0 0 0.195090322" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_003" type="box" pos="0.025359823 0.016944892 -0.015" quat="0.956940336 0 0 0.290284677" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_004" type="box" pos="0.021566757 0.021566757 -0.015" quat="0.923879533 0 0 0.382683432" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_005" type="box" pos="0.016944892 0.025359823 -0.015" quat="0.881921264 0 0 0.471396737" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_006" type="box" pos="0.011671845 0.028178326 -0.015" quat="0.831469612 0 0 0.555570233" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_007" type="box" pos="0.005950255 0.029913951 -0.015" quat="0.773010453 0 0 0.634393284" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_008" type="box" pos="0 0.0305 -0.015" quat="0.707106781 0 0 0.707106781" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_009" type="box" pos="-0.005950255 0.029913951 -0.015" quat="0.634393284 0 0 0.773010453" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_010" type="box" pos="-0.011671845 0.028178326 -0.015" quat="0.555570233 0 0 0.831469612" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_011" type="box" pos="-0.016944892 0.025359823 -0.015" quat="0.471396737 0 0 0.881921264" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_012" type="box" pos="-0.021566757 0.021566757 -0.015" quat="0.382683432 0 0 0.923879533" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_013" type="box" pos="-0.025359823 0.016944892 -0.015" quat="0.290284677 0 0 0.956940336" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_014" type="box" pos="-0.028178326 0.011671845 -0.015" quat="0.195090322 0 0 0.98078528" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_015" type="box" pos="-0.029913951 0.005950255 -0.015" quat="0.09801714 0 0 0.995184727" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_016" type="box" pos="-0.0305 0 -0.015" quat="0 0 0 1" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_017" type="box" pos="-0.029913951 -0.005950255 -0.015" quat="-0.09801714 0 0 0.995184727" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_018" type="box" pos="-0.028178326 -0.011671845 -0.015" quat="-0.195090322 0 0 0.98078528" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_019" type="box" pos="-0.025359823 -0.016944892 -0.015" quat="-0.290284677 0 0 0.956940336" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_020" type="box" pos="-0.021566757 -0.021566757 -0.015" quat="-0.382683432 0 0 0.923879533" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_021" type="box" pos="-0.016944892 -0.025359823 -0.015" quat="-0.471396737 0 0 0.881921264" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_022" type="box" pos="-0.011671845 -0.028178326 -0.015" quat="-0.555570233 0 0 0.831469612" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_023" type="box" pos="-0.005950255 -0.029913951 -0.015" quat="-0.634393284 0 0 0.773010453" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_024" type="box" pos="0 -0.0305 -0.015" quat="-0.707106781 0 0 0.707106781" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_025" type="box" pos="0.005950255 -0.029913951 -0.015" quat="-0.773010453 0 0 0.634393284" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_026" type="box" pos="0.011671845 -0.028178326 -0.015" quat="-0.831469612 0 0 0.555570233" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_027" type="box" pos="0.016944892 -0.025359823 -0.015" quat="-0.881921264 0 0 0.471396737" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_028" type="box" pos="0.021566757 -0.021566757 -0.015" quat="-0.923879533 0 0 0.382683432" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_029" type="box" pos="0.025359823 -0.016944892 -0.015" quat="-0.956940336 0 0 0.290284677" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_030" type="box" pos="0.028178326 -0.011671845 -0.015" quat="-0.98078528 0 0 0.195090322" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="ring_031" type="box" pos="0.029913951 -0.005950255 -0.015" quat="-0.995184727 0 0 0.09801714" size="0.02 0.004973816 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="hole_bottom" type="box" pos="0 0 -0.0325" quat="1 0 0 0" size="0.0505 0.0505 0.0025" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="plate_0" type="box" pos="0.085128414 0 -0.015" quat="1 0 0 0" size="0.034871586 0.12 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="plate_1" type="box" pos="-0.085128414 0 -0.015" quat="1 0 0 0" size="0.034871586 0.12 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="plate_2" type="box" pos="0 0.085128414 -0.015" quat="1 0 0 0" size="0.050256829 0.034871586 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <geom name="plate_3" type="box" pos="0 -0.085128414 -0.015" quat="1 0 0 0" size="0.050256829 0.034871586 0.015" friction="0.4 0.005 0.0001" condim="3" solref="0.002 1" solimp="0.95 0.99 0.0005 0.5 2" material="plate"/>
      <!-- END GENERATED plate -->
    </body>
  </worldbody>
</mujoco>
