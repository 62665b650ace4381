<!--
  The scene with the compiled wall-force plugin declared, for MuJoCo's own viewer:

    .venv/bin/python -m mujoco.viewer --mjcf=models/scene_native.xml

  The plugin `sloshval.wall` is registered when mujoco is imported in the project's environment
  (entry point `mujoco.plugins` in pyproject.toml); it reads the wall law from the model's
  <custom> fields (sloshval_wall = b, n, theta0, d, p), so the file is self-describing.
-->
<mujoco model="sloshval_scene_native">
  <include file="scene.xml"/>
  <extension>
    <plugin plugin="sloshval.wall">
      <instance name="sloshval_wall"/>
    </plugin>
  </extension>
</mujoco>
