<!-- arm3d: a three-joint arm (waist yaw, shoulder pitch, elbow pitch) on a fixed base, its hand
     moved between the cells of a 5x5x2 grid of targets in front of it. Position servos on the
     joints; the world computes their targets by inverse kinematics (world_procs/arm3d.py, which
     also sets the gains and moves the `goal` site to the rewarded cell). Gravity is on and each
     link is gravity-compensated (gravcomp), as a real arm's controller does. The `view` camera
     is only for rendering an episode to a GIF; the agent sees no image. -->
<mujoco model="arm3d">
  <compiler angle="radian" autolimits="true"/>
  <!-- 2 ms physics step: resolves the servos (about 30 rad/s) well; implicitfast keeps their
       damping stable -->
  <option timestep="0.002" integrator="implicitfast">
    <!-- the links move in free space above the base: no contacts to compute -->
    <flag contact="disable"/>
  </option>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <global offwidth="320" offheight="320"/>
  </visual>
  <default>
    <joint damping="0.05" armature="0.01"/>
    <position kp="30" kv="3" forcelimited="true" forcerange="-6 6"/>
  </default>
  <worldbody>
    <light pos="0.4 -0.6 1.5" dir="-0.2 0.4 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" size="1 1 0.01" rgba="0.85 0.85 0.85 1"/>
    <geom name="base" type="cylinder" size="0.07 0.15" pos="0 0 0.15" rgba="0.35 0.35 0.4 1"/>
    <camera name="view" pos="1.3 -1.1 1.0" xyaxes="0.65 0.76 0 -0.32 0.27 0.91" fovy="45"/>
    <site name="goal" pos="0.6 0.2 0.45" size="0.03" rgba="0.2 0.8 0.2 0.6"/>
    <body name="waist" pos="0 0 0.3" gravcomp="1">
      <joint name="waist" type="hinge" axis="0 0 1" range="-1.6 1.6"/>
      <geom name="waist" type="sphere" size="0.05" mass="0.5" rgba="0.35 0.35 0.4 1"/>
      <!-- pitch axes point along -y, so a positive angle raises the link -->
      <body name="upper" gravcomp="1">
        <joint name="shoulder" type="hinge" axis="0 -1 0" range="-0.8 2.2"/>
        <geom name="upper" type="capsule" fromto="0 0 0 0.4 0 0" size="0.025" mass="0.6"
              rgba="0.8 0.5 0.2 1"/>
        <body name="fore" pos="0.4 0 0" gravcomp="1">
          <joint name="elbow" type="hinge" axis="0 -1 0" range="-2.8 0.8"/>
          <geom name="fore" type="capsule" fromto="0 0 0 0.4 0 0" size="0.02" mass="0.4"
                rgba="0.8 0.5 0.2 1"/>
          <site name="hand" pos="0.4 0 0" size="0.03" rgba="0.2 0.3 0.9 1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- PD servos on the joint angles; gains and torque limits are overwritten by the world -->
    <position name="waist" joint="waist"/>
    <position name="shoulder" joint="shoulder"/>
    <position name="elbow" joint="elbow"/>
  </actuator>
</mujoco>
