"""What you see in Rerun: edit this file to change the views (``servo-energy run ... --rerun``).

``blueprint(points, varied)`` gets the entity names of the sweep points (e.g. ``["T_0.7s",
"T_0.8s", ...]``) and the swept variable (``"T"`` or ``"t1"``) and returns a Rerun blueprint.
Entities: ``/<point>/{position,speed}/{reference,actual}``, ``/<point>/motor/{current,voltage}``,
``/<point>/power/{motor,brake,grid,chopper}``, ``/<point>/dc_bus/voltage``,
``/<point>/energy/{motor,consumed,grid}``, ``/<point>/info``; ``/sweep/energy/{closed_form,
cosim,consumed}`` against the swept variable; ``/plant`` the plant record.  Units: SI (m or rad,
A, V, W, J).

``machine_blueprint(plans, axes)`` does the same for a machine cycle (``servo-energy run
gantry_pick_place --rerun ...``): ``/<plan>/<axis>/position/{reference,actual}``,
``/<plan>/<axis>/current``, ``/<plan>/<axis>/power/{motor,dc_link}``, ``/<plan>/bus/voltage``,
``/<plan>/bus/power/{grid,chopper}``, ``/<plan>/bus/energy/stored``, ``/<plan>/info``.
"""

from __future__ import annotations

import rerun.blueprint as rrb


def point_views(point: str) -> rrb.Container:
    """One sweep point: position against its reference, current, powers, energy, and its facts."""
    return rrb.Vertical(
        rrb.Horizontal(
            rrb.TimeSeriesView(origin=f"/{point}/position", name=f"{point}: position vs reference"),
            rrb.TimeSeriesView(origin=f"/{point}/motor/current", name=f"{point}: motor current"),
        ),
        rrb.Horizontal(
            rrb.TimeSeriesView(origin=f"/{point}/power", name=f"{point}: power"),
            rrb.TimeSeriesView(origin=f"/{point}/energy", name=f"{point}: energy"),
            rrb.TextDocumentView(origin=f"/{point}/info", name=f"{point}: facts"),
        ),
        name=point,
    )


def blueprint(points: list[str], varied: str) -> rrb.Blueprint:
    """The sweep's energy curve on top, one tab per point below."""
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.TimeSeriesView(origin="/sweep/energy", name=f"energy per round trip (J) vs {varied} (s)"),
            rrb.Tabs(*(point_views(p) for p in points)),
            row_shares=[1, 3],
        ),
        rrb.TimePanel(timeline="sim_time"),
    )


def machine_views(plan: str, axes: list[str]) -> rrb.Container:
    """One plan of a machine cycle: a column per axis (position, current, powers), the bus below."""
    columns = [
        rrb.Vertical(
            rrb.TimeSeriesView(origin=f"/{plan}/{axis}/position", name=f"{axis}: position vs reference"),
            rrb.TimeSeriesView(origin=f"/{plan}/{axis}/current", name=f"{axis}: motor current"),
            rrb.TimeSeriesView(origin=f"/{plan}/{axis}/power", name=f"{axis}: motor and DC-link power"),
            name=axis,
        )
        for axis in axes
    ]
    bus = rrb.Horizontal(
        rrb.TimeSeriesView(origin=f"/{plan}/bus/voltage", name="bus voltage"),
        rrb.TimeSeriesView(origin=f"/{plan}/bus/power", name="grid and chopper power"),
        rrb.TimeSeriesView(origin=f"/{plan}/bus/energy", name="stored energy"),
        rrb.TextDocumentView(origin=f"/{plan}/info", name="facts"),
    )
    return rrb.Vertical(rrb.Horizontal(*columns), bus, row_shares=[3, 1], name=plan)


def machine_blueprint(plans: list[str], axes: list[str]) -> rrb.Blueprint:
    """One tab per co-simulated plan (programmed, scheduled) of a machine cycle."""
    return rrb.Blueprint(
        rrb.Tabs(*(machine_views(plan, axes) for plan in plans)), rrb.TimePanel(timeline="sim_time")
    )
