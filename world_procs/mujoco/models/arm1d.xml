<!-- arm1d: one link turning about a vertical shoulder axis (a horizontal arm, so gravity does
     not load the joint), driven by a position servo whose gains the world sets from
     world_procs/arm1d.py (KP, KV, TORQUE_LIMIT). No camera: nothing here is rendered. -->
<mujoco model="arm1d">
  <compiler angle="radian" autolimits="true"/>
  <!-- 2 ms physics step: the servo's natural frequency (about 23 rad/s) is well resolved;
       implicitfast integrates the servo's damping stably. -->
  <option timestep="0.002" integrator="implicitfast">
    <!-- nothing touches anything: the link turns above the base without contact -->
    <flag contact="disable"/>
  </option>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
  </visual>
  <worldbody>
    <geom name="base" type="cylinder" size="0.06 0.05" pos="0 0 0.05" rgba="0.4 0.4 0.4 1"/>
    <body name="link" pos="0 0 0.12">
      <!-- range a little wider than the outermost discrete position (+-1.0 rad) -->
      <joint name="shoulder" type="hinge" axis="0 0 1" range="-1.3 1.3" damping="0.02"
             armature="0.005"/>
      <geom name="link" type="capsule" fromto="0 0 0 0.4 0 0" size="0.025" mass="0.5"
            rgba="0.8 0.5 0.2 1"/>
      <site name="hand" pos="0.4 0 0" size="0.03"/>
    </body>
  </worldbody>
  <actuator>
    <!-- a PD servo on the joint angle; gains and torque limit are overwritten by the world -->
    <position name="shoulder" joint="shoulder" kp="10" kv="1" forcelimited="true"
              forcerange="-2 2"/>
  </actuator>
</mujoco>
