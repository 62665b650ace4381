"""Default layouts sent with every recording, so that a file opens ready to read.

A run reads left to right: the 3-D rig of every engine with the run's text document under
it; the time series x1 and x2 of every engine on shared axes (tabs below them: differences
between engines and the angles in degrees); the configuration plane x1-x2 with the phase
portraits in tabs under it. A validation recording has one tab per case with the same
layout, the case's verdict and its analytic curves, and a summary tab.

The entity paths used here are made by ``viz.recording``; ``paths(prefix)`` is the one
place both read them from.
"""

from __future__ import annotations

from dataclasses import dataclass

import rerun.blueprint as rrb

__all__ = ["Paths", "paths", "run_layout", "run_blueprint", "validation_blueprint", "TIMELINE"]

#: The one timeline of a recording: the paper's dimensionless time t_bar (logged as a duration).
TIMELINE = "t_bar"


@dataclass(frozen=True)
class Paths:
    """Entity paths of one run's subtree (``prefix`` is "" for a run, "/cases/<id>" for a case)."""

    prefix: str

    def _p(self, tail: str) -> str:
        return f"{self.prefix}/{tail}"

    @property
    def rig(self) -> str:
        return self._p("rig")

    @property
    def series(self) -> str:
        return self._p("series")

    @property
    def diff(self) -> str:
        return self._p("diff")

    @property
    def plane(self) -> str:
        return self._p("plane/config")

    @property
    def phase(self) -> str:
        return self._p("plane/phase")

    @property
    def info(self) -> str:
        return self._p("info")

    @property
    def verdict(self) -> str:
        return self._p("verdict")

    @property
    def curves(self) -> str:
        return self._p("curves")


def paths(prefix: str = "") -> Paths:
    prefix = prefix.rstrip("/")
    if prefix and not prefix.startswith("/"):
        prefix = "/" + prefix
    return Paths(prefix)


def _bounds(box) -> rrb.VisualBounds2D | None:
    if box is None:
        return None
    (x0, x1), (y0, y1) = box
    return rrb.VisualBounds2D(x_range=[x0, x1], y_range=[y0, y1])


def _axis(ranges, key):
    if not ranges or key not in ranges:
        return None
    return rrb.ScalarAxis(range=list(ranges[key]))


def run_layout(prefix: str = "", name: str | None = None, rig_eye=None, plane_bounds=None,
               series_ranges: dict | None = None, extra: list | None = None, liquid: bool = False) -> rrb.Container:
    """The run layout of one subtree (see the module docstring).

    rig_eye: (position, look_target) of the 3-D camera; plane_bounds: ((x_min, x_max),
    (y_min, y_max)) of the configuration plane; series_ranges: series name ("x1", "x2",
    "theta_deg", "phi_deg", "diff_x1", "diff_x2") -> (min, max) of its y axis, so that a plot
    opens showing all of its data; extra: more views for the right column; liquid: the run has a liquid
    engine (its wall force and free-surface elevations get tabs of their own).
    """
    p = paths(prefix)
    r = series_ranges
    eye = None
    if rig_eye is not None:
        eye = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=rig_eye[0], look_target=rig_eye[1],
                                eye_up=[0.0, 0.0, 1.0])
    rig = rrb.Spatial3DView(origin=p.rig, name="rig (every engine)", eye_controls=eye,
                            line_grid=rrb.LineGrid3D(visible=True, spacing=0.25))
    left = rrb.Vertical(rig, rrb.TextDocumentView(origin=p.info, name="parameters"), row_shares=[3, 1])
    series = rrb.Vertical(
        rrb.TimeSeriesView(origin=f"{p.series}/x1", name="x1 = theta/theta0", axis_y=_axis(r, "x1")),
        rrb.TimeSeriesView(origin=f"{p.series}/x2", name="x2 = phi/theta0", axis_y=_axis(r, "x2")),
        rrb.Tabs(
            rrb.TimeSeriesView(origin=f"{p.diff}/x1", name="x1 difference", axis_y=_axis(r, "diff_x1")),
            rrb.TimeSeriesView(origin=f"{p.diff}/x2", name="x2 difference", axis_y=_axis(r, "diff_x2")),
            rrb.TimeSeriesView(origin=f"{p.series}/theta_deg", name="theta [deg]", axis_y=_axis(r, "theta_deg")),
            rrb.TimeSeriesView(origin=f"{p.series}/phi_deg", name="phi [deg]", axis_y=_axis(r, "phi_deg")),
            *([rrb.TimeSeriesView(origin=f"{p.series}/liquid/force", name="liquid: force on the tank [N]"),
               rrb.TimeSeriesView(origin=f"{p.series}/liquid/elevation", name="liquid: walls and probes [m]")]
              if liquid else []),
        ),
    )
    right_parts = [
        rrb.Spatial2DView(origin=p.plane, name="configuration plane x1 (right), x2 (down)",
                          visual_bounds=_bounds(plane_bounds)),
        rrb.Tabs(
            rrb.Spatial2DView(origin=f"{p.phase}/x1", name="phase x1, x1' (down)"),
            rrb.Spatial2DView(origin=f"{p.phase}/x2", name="phase x2, x2' (down)"),
        ),
    ]
    right_parts.extend(extra or [])
    right = rrb.Vertical(*right_parts)
    return rrb.Horizontal(left, series, right, column_shares=[3, 3, 2], name=name)


def _panels(collapse: bool) -> list:
    state = "collapsed" if collapse else None
    return [rrb.BlueprintPanel(state=state), rrb.SelectionPanel(state=state),
            rrb.TimePanel(timeline=TIMELINE, state="expanded")]


def run_blueprint(rig_eye=None, plane_bounds=None, series_ranges=None, liquid: bool = False) -> rrb.Blueprint:
    """The default blueprint of ``record_run``."""
    return rrb.Blueprint(run_layout("", rig_eye=rig_eye, plane_bounds=plane_bounds, series_ranges=series_ranges,
                                    liquid=liquid),
                         *_panels(True),
                         auto_layout=False, auto_views=False)


def validation_blueprint(cases: list[dict], summary_path: str = "/summary") -> rrb.Blueprint:
    """The default blueprint of ``record_validation``.

    ``cases``: one dict per case in report order with ``id``, ``has_run`` (trajectories were
    logged), ``has_curves``, and optionally ``rig_eye``, ``plane_bounds``, ``series_ranges`` and
    ``curve_bounds``. The first case with
    trajectories is the tab shown on opening.
    """
    tabs = []
    active = None
    for c in cases:
        p = paths(f"/cases/{c['id']}")
        verdict = rrb.TextDocumentView(origin=p.verdict, name="verdict")
        curves = None
        if c.get("has_curves"):
            curves = rrb.Spatial2DView(origin=p.curves, name="analytic curves (y down)",
                                       visual_bounds=_bounds(c.get("curve_bounds")))
        if c.get("has_run"):
            extra = [verdict] + ([curves] if curves is not None else [])
            tabs.append(run_layout(p.prefix, name=c["id"], rig_eye=c.get("rig_eye"),
                                   plane_bounds=c.get("plane_bounds"), series_ranges=c.get("series_ranges"),
                                   extra=extra, liquid=bool(c.get("liquid"))))
            if active is None:
                active = len(tabs) - 1
        else:
            parts = [verdict] + ([curves] if curves is not None else [])
            tabs.append(rrb.Horizontal(*parts, name=c["id"]))
    tabs.append(rrb.TextDocumentView(origin=summary_path, name="summary"))
    if active is None:
        active = len(tabs) - 1
    return rrb.Blueprint(rrb.Tabs(*tabs, active_tab=active), *_panels(True), auto_layout=False, auto_views=False)
