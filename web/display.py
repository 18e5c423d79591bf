"""What the panel shows as the run goes: the status above the tabs, the event log, and the
reward and change plots, refreshed at most every `PLOT_PERIOD` while playing.

Split out of `web.app` so that drawing the run (throttled, under the run lock) is apart from
the widgets that control it (`web.panel`) and from the record it draws (`web.record`). The
`Display` owns the throttle's state and is given the app, whose panel holds the handles.
"""

from __future__ import annotations

import contextlib
import time

import numpy as np

from web.methods import method_title
from web.panel import INTEGER_INCRS
from web.readout import explain_mode
from web.runner import PLOT_PERIOD
from web.safety import md_escape


class Display:
    """The live parts of `app`'s page."""

    def __init__(self, app) -> None:
        self.app = app
        self.last_refresh = 0.0
        self.stale = False  # a throttled refresh left something out (the stepping loop catches up)

    def status_markdown(self) -> str:
        """The status above the tabs."""
        app = self.app
        s = app.stats
        title = md_escape(app.scenario.title)  # a scenario file's words, a method's name: text, not Markdown
        restarting = app.restarts.status_line()
        if app.driver is None:
            return (f"{restarting}**{title}**  \n*Preparing the agent (the first start compiles numba kernels)...*"
                    + (f"  \n{md_escape(s.last_event)}" if s.last_event != "-" else ""))
        mode = s.mode if s.mode else getattr(app.agent, "mode", "-")
        ghost = ""
        if app.ghost is not None:
            ghost = (f"  \nghost: {md_escape(method_title(app.ghost.method))} · episode {app.ghost.driver.episode} · "
                     f"reward {app.ghost.driver.total_reward:.0f}")
        return (
            f"{restarting}**{title}**  \n"
            f"{md_escape(app.panel.title_of(app.method))} · episode **{s.episode}** · step **{s.step}** · "
            f"reward **{s.reward:.0f}**  \n"
            f"mode **{md_escape(explain_mode(mode, app.method, s.changed_here))}**  \n"
            f"{app.readout.numbers()}{ghost}"
        )

    def refresh(self, force: bool = False) -> None:
        """Update the readout and plots; throttled unless forced (the loop catches up later)."""
        app = self.app
        gui = app.panel.gui
        now = time.perf_counter()
        if not force and now - self.last_refresh < PLOT_PERIOD:
            self.stale = True
            return
        self.last_refresh = now
        self.stale = False
        with app.run_lock:
            if "status" not in gui:
                return
            gui["status"].content = self.status_markdown()
            if app.driver is None:
                return
            log = app.readout.log_markdown()
            if log != gui["log"].content:  # most refreshes bring no new event
                gui["log"].content = log
            app.camera.follow_agent()
            if app.record.dirty:
                app.record.dirty = False
                self._update_plots()

    def mark_plots(self) -> None:
        self.app.record.dirty = True
        self.refresh(force=True)

    def add_reward_plot(self, in_plots_tab: bool = False) -> None:
        """The reward plot: one series per agent (two when comparing side by side)."""
        app = self.app
        gui = app.panel.gui
        series = [{"label": "episode"}, {"label": app.panel.title_of(app.method), "stroke": "#2a6", "width": 2}]
        if app.compare:
            series.append({"label": f"{method_title(app.compare_with)} (ghost)", "stroke": "#999", "width": 2,
                           "dash": [6, 4]})
        old = gui.get("reward_plot")
        if old is not None and [s.get("label") for s in old.series] == [s["label"] for s in series]:
            return
        outer = contextlib.nullcontext() if in_plots_tab else gui["plots_tab"]
        with outer:
            handle = app.server.gui.add_uplot(
                tuple(np.zeros(0) for _ in series), tuple(series),
                title="Reward per episode", scales={"x": {"time": False}}, aspect=1.6,
                # Integer ticks for episodes; room for "-1,000" on the reward axis.
                axes=({"incrs": INTEGER_INCRS, "label": "episode"}, {"size": 64, "label": "reward"}),
                padding=(14, 12, 0, 0),  # the top tick's label is not cut off
                order=old.order if old is not None else None)
        if old is not None:
            old.remove()
        gui["reward_plot"] = handle

    def _update_plots(self) -> None:
        app = self.app
        gui = app.panel.gui
        data = app.reward_series()
        plot = gui["reward_plot"]
        if len(plot.series) == len(data):
            plot.data = data
        watched = app.watched_state()
        series = app.record.history.get(watched)
        if series:
            arr = np.asarray(series, np.float64)
            reading = np.nan_to_num(arr[:, 1], nan=0.0)
            gui["change_plot"].data = (arr[:, 0], reading, arr[:, 2])
            gui["change_plot"].title = f"State {app.state_text(watched)}"
