<!-- Slider-v0, the env that tests/plugin_env.rs registers: a block on a rail, pushed by a motor. -->
<mujoco model="slider">
  <option timestep="0.01"/>
  <worldbody>
    <body name="block">
      <joint name="slide" type="slide" axis="1 0 0" damping="0.5"/>
      <geom name="block_geom" type="box" size="0.1 0.1 0.1" density="1000"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="push" joint="slide" gear="20" ctrllimited="true" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
