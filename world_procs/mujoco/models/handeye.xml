<!-- handeye: a two-joint arm (pan about z, tilt about -y) whose dark hand can swing in front of
     a fixed camera (the robot's eye, 15 cm above the shoulder) that looks past it at a
     checkered wall. Position servos on both joints, gains set by world_procs/handeye.py; the
     links are gravity-compensated. The hand is the only dark thing in view, so the reward
     calculator finds it in the image by its brightness. -->
<mujoco model="handeye">
  <compiler angle="radian" autolimits="true"/>
  <!-- 2 ms physics step with implicitfast: the servos (about 20 rad/s) are well resolved -->
  <option timestep="0.002" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <visual>
    <!-- no shadows, no multisampling and coarse spheres and capsules: a 64 x 64 frame renders
         in about 0.2 ms on one CPU core -->
    <quality shadowsize="0" offsamples="0" numslices="12" numstacks="8"/>
    <global offwidth="320" offheight="320"/>
    <headlight ambient="0.5 0.5 0.5" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="checker" type="2d" builtin="checker" rgb1="0.95 0.95 0.95"
             rgb2="0.55 0.55 0.6" width="64" height="64"/>
    <material name="wall" texture="checker" texrepeat="8 5" specular="0"/>
    <material name="hand" rgba="0.03 0.03 0.03 1" specular="0" shininess="0"/>
  </asset>
  <default>
    <joint damping="0.05" armature="0.005"/>
    <position kp="20" kv="2" forcelimited="true" forcerange="-4 4"/>
  </default>
  <worldbody>
    <!-- the floor is a thin box, not a plane: MuJoCo draws a plane as a grid of many quads,
         which cost 5 ms a frame on the CPU against 0.2 ms for the whole scene without it -->
    <geom name="floor" type="box" pos="0 0 -0.01" size="3 3 0.01" rgba="0.7 0.7 0.7 1"/>
    <!-- the wall the eye looks at: 2 m ahead, filling the view -->
    <geom name="wall" type="box" pos="2 0 1" size="0.02 2.5 1.5" material="wall"/>
    <geom name="post" type="cylinder" pos="0 0 0.175" size="0.04 0.175" rgba="0.4 0.4 0.45 1"/>
    <!-- the eye: looks along +x (image right is -y, image up is +z), 45 degrees vertical -->
    <camera name="eye" pos="0 0 0.5" xyaxes="0 -1 0 0 0 1" fovy="45"/>
    <camera name="side" pos="-0.5 -1.0 1.0" xyaxes="1 -1.2 0 0.6 0.5 2.44" fovy="55"/>
    <body name="pan" pos="0 0 0.35" gravcomp="1">
      <joint name="pan" type="hinge" axis="0 0 1" range="-1.0 1.0"/>
      <geom name="shoulder" type="sphere" size="0.035" mass="0.3" rgba="0.4 0.4 0.45 1"/>
      <body name="link" gravcomp="1">
        <joint name="tilt" type="hinge" axis="0 -1 0" range="-0.6 1.3"/>
        <geom name="link" type="capsule" fromto="0 0 0 0.33 0 0" size="0.012" mass="0.2"
              rgba="0.8 0.5 0.2 1"/>
        <geom name="hand" type="sphere" pos="0.4 0 0" size="0.07" mass="0.2" material="hand"/>
        <site name="hand" pos="0.4 0 0" size="0.01"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="pan" joint="pan"/>
    <position name="tilt" joint="tilt"/>
  </actuator>
</mujoco>
