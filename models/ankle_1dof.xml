<!-- One-DOF ankle of the paper's eq. 1 (J th'' + B th' + K th = u - u_d).
     Inertia, damping, stiffness and timestep are placeholders: aafo_bench/plant.py sets
     them from aafo_bench/params.py through MjSpec, and tests/test_plant.py pins the
     compiled model to those constants. Gravity is off: eq. 1 has no gravity term (the
     foot's weight torque is part of what the ESO estimates on a real device). -->
<mujoco model="ankle_1dof">
  <compiler angle="radian" autolimits="true"/>
  <!-- Eq. 1 has no contacts and no constraints (the geoms are visual only, the hinge has no
       limit): their pipeline is switched off, which saves a quarter of each RK4 step and
       changes nothing (tests/test_plant.py runs with it on and compares bits). -->
  <option timestep="0.0001" integrator="RK4" gravity="0 0 0">
    <flag contact="disable" constraint="disable"/>
  </option>
  <visual>
    <global offwidth="800" offheight="600"/>
  </visual>
  <worldbody>
    <light name="key" pos="0.3 -0.6 0.8" dir="-0.3 0.6 -0.8"/>
    <camera name="side" pos="0.05 -0.9 0.15" xyaxes="1 0 0 0 0 1"/>
    <body name="shank" pos="0 0 0">
      <geom name="shank_geom" type="capsule" fromto="0 0 0.05 0 0 0.40" size="0.035"
            rgba="0.8 0.7 0.6 1" contype="0" conaffinity="0"/>
      <body name="foot" pos="0 0 0">
        <!-- Axis -y: positive angle lifts the toes (dorsiflexion) in the x-z plane. -->
        <joint name="ankle" type="hinge" axis="0 -1 0" damping="0" stiffness="0 0 0"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
        <geom name="foot_geom" type="box" pos="0.06 0 -0.03" size="0.13 0.045 0.015"
              rgba="0.3 0.5 0.8 1" contype="0" conaffinity="0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <!-- The actuator torque tau_a = u - u_d [N m]. -->
    <motor name="ankle_torque" joint="ankle" gear="1"/>
    <!-- The external disturbance torque [N m], positive in the dorsiflexion sense. -->
    <motor name="disturbance" joint="ankle" gear="1"/>
  </actuator>
  <sensor>
    <jointpos name="ankle_angle" joint="ankle"/>
    <jointvel name="ankle_velocity" joint="ankle"/>
  </sensor>
</mujoco>
