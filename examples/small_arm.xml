<!-- A small arm written as MuJoCo Menagerie writes one: rotor armature, joint damping and frictionloss, motors whose
     gear × ctrlrange are the torque limits, an attachment site for the tool. examples/menagerie_arm.py runs it when
     it is given no file. -->
<mujoco model="small_arm">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>
  <default><joint axis="0 1 0" range="-2.5 2.5" armature="0.05" damping="1.5" frictionloss="0.4"/></default>
  <worldbody>
    <body name="link1" pos="0 0 0.1">
      <joint name="joint1" axis="0 0 1" damping="4"/>
      <inertial pos="0 0 0.1" mass="3" diaginertia="0.02 0.02 0.01"/>
      <body name="link2" pos="0 0 0.2">
        <joint name="joint2"/>
        <inertial pos="0 0 0.15" mass="2" diaginertia="0.02 0.02 0.004"/>
        <body name="link3" pos="0 0 0.3">
          <joint name="joint3" axis="0 0 1" armature="0" damping="0.5" frictionloss="0.2"/>
          <inertial pos="0 0.01 0.04" mass="0.3" diaginertia="4e-4 4e-4 2e-4"/>
          <site name="attachment_site" pos="0 0 0.08"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="joint1" gear="50" ctrlrange="-1 1"/>
    <motor joint="joint2" gear="50" ctrlrange="-1 1"/>
    <motor joint="joint3" gear="10" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
