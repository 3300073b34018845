<!-- visual_search: a small differential-drive robot in a 4 m x 4 m room whose four walls differ
     in contrast (bold black-and-white squares, mid-gray squares, plain light gray, plain dark
     gray), with a forward camera. The robot is a planar body (slides along x and y, a hinge
     about z) driven by velocity servos; world_procs/visual_search.py turns its wheel commands
     (forward speed and turn rate) into those velocities every physics step, so it can only
     drive along its heading and turn, as a differential drive does. Nothing collides: the
     robot's cells lie well inside the walls. -->
<mujoco model="visual_search">
  <compiler angle="radian" autolimits="true"/>
  <!-- 10 ms physics step: the velocity servos (time constant 20 ms) are stable with
       implicitfast; the drive controller runs at 100 Hz -->
  <option timestep="0.01" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>
  <visual>
    <!-- no shadows, no multisampling and coarse spheres and capsules: a 64 x 64 frame renders
         in about 0.2 ms on one CPU core -->
    <quality shadowsize="0" offsamples="0" numslices="12" numstacks="8"/>
    <global offwidth="320" offheight="320"/>
    <headlight ambient="0.6 0.6 0.6" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="bold" type="2d" builtin="checker" rgb1="0.95 0.95 0.95" rgb2="0.05 0.05 0.05"
             width="64" height="64"/>
    <texture name="mid" type="2d" builtin="checker" rgb1="0.7 0.7 0.7" rgb2="0.45 0.45 0.45"
             width="64" height="64"/>
    <!-- squares of about 0.5 m on a 4 m wall: coarse enough to survive the 10 x 10 blocks -->
    <material name="bold" texture="bold" texrepeat="4 2" specular="0"/>
    <material name="mid" texture="mid" texrepeat="4 2" specular="0"/>
    <material name="light" rgba="0.75 0.75 0.75 1" specular="0"/>
    <material name="dark" rgba="0.35 0.35 0.35 1" specular="0"/>
  </asset>
  <default>
    <geom contype="0" conaffinity="0"/>
    <velocity kv="100"/>
  </default>
  <worldbody>
    <!-- the floor is a thin box, not a plane: MuJoCo draws a plane as a grid of many quads,
         which cost 5 ms a frame on the CPU against 0.2 ms for the whole scene without it -->
    <geom name="floor" type="box" pos="0 0 -0.01" size="2 2 0.01" rgba="0.55 0.55 0.55 1"/>
    <geom name="wall_north" type="box" pos="0 2 1.5" size="2 0.02 1.5" material="bold"/>
    <geom name="wall_east" type="box" pos="2 0 1.5" size="0.02 2 1.5" material="mid"/>
    <geom name="wall_south" type="box" pos="0 -2 1.5" size="2 0.02 1.5" material="light"/>
    <geom name="wall_west" type="box" pos="-2 0 1.5" size="0.02 2 1.5" material="dark"/>
    <camera name="overhead" pos="0 0 6.5" xyaxes="1 0 0 0 1 0" fovy="36"/>
    <body name="robot" pos="0 0 0.08">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <geom name="chassis" type="box" size="0.15 0.1 0.05" mass="2" rgba="0.2 0.4 0.8 1"/>
      <geom name="wheel_left" type="cylinder" pos="0 0.12 0" zaxis="0 1 0" size="0.07 0.015"
            mass="0.1" rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_right" type="cylinder" pos="0 -0.12 0" zaxis="0 1 0" size="0.07 0.015"
            mass="0.1" rgba="0.1 0.1 0.1 1"/>
      <geom name="mast" type="box" pos="0.12 0 0.12" size="0.02 0.02 0.08" mass="0.1"
            rgba="0.2 0.4 0.8 1"/>
      <!-- the forward camera, 0.3 m above the floor, looking along the body's x axis -->
      <camera name="eye" pos="0.15 0 0.22" xyaxes="0 -1 0 0 0 1" fovy="60"/>
    </body>
  </worldbody>
  <actuator>
    <velocity name="x" joint="x"/>
    <velocity name="y" joint="y"/>
    <velocity name="yaw" joint="yaw"/>
  </actuator>
</mujoco>
