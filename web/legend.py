"""The legend: what every colour in the scene means, as HTML swatches for the control panel.

Built from the colour constants the scene draws with (`web.palette`, `voxelhome.blocks`), so the
legend cannot drift from the picture.
"""

from __future__ import annotations

from html import escape

import numpy as np

from voxelhome.blocks import COLORS, FLOOR, OBSTACLE, WALL
from web import palette as sc


def _hex(rgb) -> str:
    r, g, b = (int(c) for c in np.asarray(rgb).reshape(-1)[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


def legend_entries(item_color=None) -> list[tuple[str, str, str]]:
    """(name, CSS colour or gradient, what it means) for everything the scene draws."""
    ramp = ", ".join(_hex(c) for c in sc.heat(np.linspace(0, 1, 4)))
    item = _hex(item_color) if item_color is not None else "#f0f0f0"
    return [
        ("agent", _hex(sc.BODY_COLOR), "the agent; the yellow arrow on its head points where it faces"),
        ("item", item, "the task's item where it lies (carried: in the agent's hands)"),
        ("landmark", _hex(sc.LANDMARK_COLOR), "a task landmark tile (where the item lies or goes, the goal)"),
        ("obstacle", _hex(COLORS[OBSTACLE]), "an obstacle you dropped (or a scenario's scripted one)"),
        ("wall / floor", f"linear-gradient(90deg, {_hex(COLORS[WALL])} 50%, {_hex(COLORS[FLOOR])} 50%)",
         "the house as built"),
        ("trail", f"linear-gradient(90deg, {_hex(sc.TRAIL_TAIL)}, {_hex(sc.TRAIL_HEAD)})",
         "the agent's recent path, brightest where it is now"),
        ("detected change", _hex(sc.CHANGE_COLOR),
         "where the agent noticed the world differs from the source task, and its heading there"),
        ("closure", _hex(sc.CLOSURE_COLOR),
         "the n-step closure: the states the agent may explore (the sub-space); outlined above the walls"),
        ("frontier / local goals", f"linear-gradient(90deg, {_hex(sc.FRONTIER_LOW)}, {_hex(sc.FRONTIER_HIGH)})",
         "frontier states, where the sub-space hands back to the source policy; brighter = higher potential"),
        ("best local goal", _hex(sc.LOCAL_GOAL_COLOR),
         "framed in black: the frontier state of highest potential, where exploration is drawn to"),
        ("local policy", "#ffffff", "arrows of the sub-space's solved policy, while it is in use"),
        ("source policy", _hex(sc.SOURCE_POLICY_COLOR), "layer: the source task's policy (forward moves)"),
        ("value scale", f"linear-gradient(90deg, {ramp})", "layer: the source value, low (dark blue) to high (yellow)"),
    ]


def legend_html(item_color=None) -> str:
    rows = "".join(
        f'<tr><td style="padding:2px 6px 2px 0;vertical-align:top"><span data-legend="{escape(name)}" '
        f'style="display:inline-block;width:14px;height:14px;border:1px solid #555;background:{color}"></span></td>'
        f'<td style="padding:2px 0;font-size:0.85em"><b>{escape(name)}</b>: {escape(text)}</td></tr>'
        for name, color, text in legend_entries(item_color)
    )
    return f'<table style="border-collapse:collapse">{rows}</table>'
