<!-- quad3d: an X-configuration quadcopter of about 1 kg, one free body with four rotors. Each
     rotor is a motor on a site at the end of an arm: thrust along the body's z axis and a
     reaction torque about it (gear[5] = +-KM, the rotor's torque per newton of thrust; front-left
     and rear-right spin one way, front-right and rear-left the other). Frame: z up, x forward
     (east at zero yaw), y left. No camera: nothing here is rendered. -->
<mujoco model="quad3d">
  <compiler angle="radian" autolimits="true"/>
  <!-- 10 ms physics step: the attitude loop (about 24 rad/s) runs at 100 Hz, like a flight
       controller's position/attitude rate; halving it changes the flights by < 1 mm -->
  <option timestep="0.01" integrator="implicitfast" gravity="0 0 -9.81"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.3 0.3 0.35 1"/>
    <!-- KM = 0.016 m: a small propeller's torque-to-thrust ratio; thrust 0..6 N per rotor -->
    <motor ctrlrange="0 6"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="6 6 0.1" rgba="0.8 0.8 0.8 1"/>
    <body name="quad" pos="0 0 1">
      <!-- damping on the free joint's 6 dofs: a little air drag, N s/m and N m s/rad -->
      <joint name="root" type="free" damping="0.05"/>
      <geom name="core" type="box" size="0.06 0.06 0.025" mass="0.6"/>
      <geom name="arm_fl" type="capsule" fromto="0 0 0 0.12 0.12 0" size="0.01" mass="0.05"/>
      <geom name="arm_fr" type="capsule" fromto="0 0 0 0.12 -0.12 0" size="0.01" mass="0.05"/>
      <geom name="arm_rl" type="capsule" fromto="0 0 0 -0.12 0.12 0" size="0.01" mass="0.05"/>
      <geom name="arm_rr" type="capsule" fromto="0 0 0 -0.12 -0.12 0" size="0.01" mass="0.05"/>
      <geom name="prop_fl" type="cylinder" pos="0.12 0.12 0.02" size="0.05 0.005" mass="0.05" rgba="0.9 0.3 0.2 1"/>
      <geom name="prop_fr" type="cylinder" pos="0.12 -0.12 0.02" size="0.05 0.005" mass="0.05" rgba="0.9 0.3 0.2 1"/>
      <geom name="prop_rl" type="cylinder" pos="-0.12 0.12 0.02" size="0.05 0.005" mass="0.05"/>
      <geom name="prop_rr" type="cylinder" pos="-0.12 -0.12 0.02" size="0.05 0.005" mass="0.05"/>
      <site name="rotor_fl" pos="0.12 0.12 0.02"/>
      <site name="rotor_fr" pos="0.12 -0.12 0.02"/>
      <site name="rotor_rl" pos="-0.12 0.12 0.02"/>
      <site name="rotor_rr" pos="-0.12 -0.12 0.02"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="rotor_fl" site="rotor_fl" gear="0 0 1 0 0 -0.016"/>
    <motor name="rotor_fr" site="rotor_fr" gear="0 0 1 0 0 0.016"/>
    <motor name="rotor_rl" site="rotor_rl" gear="0 0 1 0 0 0.016"/>
    <motor name="rotor_rr" site="rotor_rr" gear="0 0 1 0 0 -0.016"/>
  </actuator>
</mujoco>
