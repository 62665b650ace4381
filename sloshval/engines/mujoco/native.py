"""The compiled passive plugin ``sloshval.wall``: whether it is there, and why not.

``native/sloshval_wall.c`` is built by the project's install as the extension module
``sloshval.engines.mujoco._native``; importing it (after mujoco: the library names libmujoco as NEEDED
without a path) registers the plugin with MuJoCo. This module is the one place that loads it
and answers ``native_available``; the model builder, the passive stage and the engine all ask
here, so the import edges run one way (engine -> passive -> model -> native).
"""

from __future__ import annotations

import importlib
import warnings

__all__ = ["PLUGIN_NAME", "native_available", "native_status"]

PLUGIN_NAME = "sloshval.wall"

_NATIVE: dict = {}

_PROBE = ('<mujoco><extension><plugin plugin="sloshval.wall"><instance name="sloshval_wall"/></plugin>'
          '</extension><custom><numeric name="sloshval_wall" data="1 2 1 0 0"/>'
          '<text name="sloshval_theta" data="q:1"/></custom><worldbody><body><joint name="q"/>'
          '<geom size="0.1" mass="1"/></body></worldbody></mujoco>')


def _load() -> tuple[bool, str]:
    if "ok" in _NATIVE:
        return _NATIVE["ok"], _NATIVE["reason"]
    # here, not at the top: mujoco runs its plugin entry points (sloshval's among them) while it is
    # imported, so this module must import without importing mujoco; and sloshval.engines.mujoco._native needs
    # libmujoco loaded first (it names it without a path)
    import mujoco  # noqa: PLC0415  (defers mujoco: see above)

    try:
        importlib.import_module("sloshval.engines.mujoco._native")
        ok, reason = True, "native plugin `sloshval.wall` loaded from sloshval.engines.mujoco._native"
    except ImportError as exc:
        ok, reason = False, (f"the native passive plugin is not available ({exc}); "
                             f"the MuJoCo engine uses the Python callback (slower, same results)")
    if ok:
        try:
            mujoco.MjData(mujoco.MjSpec.from_string(_PROBE).compile())
        except Exception as exc:  # the module imported but the plugin did not register
            ok, reason = False, (f"sloshval.engines.mujoco._native imported but the plugin `sloshval.wall` did not "
                                 f"register ({exc}); "
                                 f"the MuJoCo engine uses the Python callback")
    _NATIVE["ok"], _NATIVE["reason"] = ok, reason
    if not ok:
        warnings.warn(f"sloshval: {reason}", RuntimeWarning, stacklevel=3)
    return ok, reason


def native_available() -> bool:
    """Whether the compiled passive plugin is loaded (the reason is ``native_status()[1]``)."""
    return _load()[0]


def native_status() -> tuple[bool, str]:
    """(available, reason in words)."""
    return _load()
