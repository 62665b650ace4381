"""The shipped models of sloshval, installed as its package data ``sloshval.models``: the MJCF rigs
(``rig.xml``, ``rig_tree.xml``) and scenes (``scene.xml``, ``scene_native.xml``), the scenarios
(``scenarios/*.toml``) and the records (``data/*.csv``). Code finds them through
``sloshval.core.resources.models_dir``, never by a path relative to its own file."""
