"""The control panel: its widgets (the Run, Setup and Plots tabs), what each one does, and the
scenario and method menus.

Split out of `web.app` so the page's controls are built and wired in one place. The `Panel`
owns the widget handles (`gui`, key -> handle; `web.guard` lets clients use only these) and the
menus' choices, and is given the app, whose methods (play, step, restart, ...) the widgets call.
What the panel shows as the run goes (status, log, plots) is `web.display`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from seapot.exceptions import ConfigError
from web.editpanel import build_edit_controls
from web.legend import legend_html
from web.methods import method_names, method_title
from web.runner import SPEED_RANGE
from web.scenarios import ViewerScenario, house_scenarios, resolve_scenario, scenario_files
from web.scene import LAYER_LABELS, LayerToggles

COMPARE_METHOD = "rmax"  # the side-by-side ghost: learning from nothing, on the same edits
# uPlot tick increments: whole numbers only (episodes and visits are counted, not measured).
INTEGER_INCRS = tuple(float(m * 10 ** e) for e in range(7) for m in (1, 2, 5))
# Keyboard control, MiniGrid's manual control: (what, the button's label, hotkeys). viser's own
# keyboard camera controls also take the arrows (the camera turns a little with each press; viser
# has no server-side switch for them), so I / J / L do the same without touching the camera.
KEYS = (("forward", "forward (up / I)", ("arrowup", "I")), ("left", "turn left (left / J)", ("arrowleft", "J")),
        ("right", "turn right (right / L)", ("arrowright", "L")), ("use", "pick up / put down (space)", ("space",)))


# The status stays in view while the panel scrolls: the element after this marker is made
# sticky (viser draws an html element's content as given; the ancestors' overflow must be
# visible for `position: sticky` to hold inside the panel's scroll area).
PIN_STATUS = """<span data-seapot-pin></span><style>
.mantine-ScrollArea-viewport div:has([data-seapot-pin]) { overflow: visible !important; }
div:has(> [data-seapot-pin]) { display: none; }
div:has(> [data-seapot-pin]) + div { position: sticky; top: 0; z-index: 3; background: var(--mantine-color-body);
  border-bottom: 1px solid var(--mantine-color-default-border); padding-bottom: 0.3em;
  box-shadow: 0 -1em 0 var(--mantine-color-body); }
</style>"""


def n_max(world) -> int:
    """The largest closure size n worth offering: enough steps to reach any cell of the house
    from any other (moves plus the turns on the way), beyond which the closure stops growing."""
    return int(world.width + world.depth + 2)


def scenario_label(scenario: ViewerScenario) -> str:
    """The scenario menu's label for `scenario`."""
    return f"file: {Path(scenario.name).name}" if scenario.name.endswith(".toml") else scenario.name


class Panel:
    """The widgets of `app`'s page (built once the server is up, by `build`)."""

    def __init__(self, app) -> None:
        self.app = app
        self.gui: dict[str, object] = {}
        self.choices: dict[str, str] = {}  # scenario menu label -> what `resolve_scenario` takes
        self.method_titles: dict[str, str] = {}  # method menu entry -> method name

    def build(self) -> None:
        app, g = self.app, self.gui
        gui = app.server.gui
        if app.exposed:
            g["exposure"] = gui.add_markdown(app.exposure_markdown())
        g["pin"] = gui.add_html(PIN_STATUS)
        g["status"] = gui.add_markdown("*Preparing the agent...*")
        tabs = gui.add_tab_group()
        g["tabs"] = tabs
        with tabs.add_tab("Run"):
            g["play"] = gui.add_button("Pause" if app.playing else "Play")
            g["step"] = gui.add_button("Step")
            g["reset"] = gui.add_button("Reset (new agent; your edits stay)")
            g["speed"] = gui.add_slider("Steps / s", min=SPEED_RANGE[0], max=SPEED_RANGE[1], step=1,
                                        initial_value=min(max(app.speed, SPEED_RANGE[0]), SPEED_RANGE[1]))
            g["pause_on_change"] = gui.add_checkbox("Pause on change detected", initial_value=app.pause_on_change)
            build_edit_controls(app, gui, g)
            with gui.add_folder("Event log (newest first)"):
                g["log"] = gui.add_markdown(app.readout.log_markdown())
            with gui.add_folder("Keyboard: take over the agent", expand_by_default=False):
                gui.add_markdown("**Up** (or **I**) forward, **left / right** (or **J / L**) turn, **space** pick up "
                                 "or put down: each key pauses the run and takes that step; the agent learns "
                                 "from what you do. The arrows also turn the camera a little (viser's own keys).")
                for what, label, _ in KEYS:
                    g[f"key_{what}"] = gui.add_button(label)
            with gui.add_folder("Legend"):
                g["legend"] = gui.add_html(legend_html())
            with gui.add_folder("View"):
                for key in LayerToggles.__dataclass_fields__:
                    g[f"layer_{key}"] = gui.add_checkbox(LAYER_LABELS[key], initial_value=getattr(LayerToggles(), key))
                g["top_down"] = gui.add_checkbox("Top-down view", initial_value=app.top_down)
                g["follow"] = gui.add_checkbox("Camera follows the agent", initial_value=app.follow)
                g["frame"] = gui.add_button("Frame the house")
        with tabs.add_tab("Setup"):
            self.choices = self._scenario_choices()
            g["scenario"] = gui.add_dropdown("Scenario", tuple(self.choices),
                                             initial_value=scenario_label(app.scenario))
            self.method_titles = self._method_choices()
            g["method"] = gui.add_dropdown("Method", tuple(self.method_titles),
                                           initial_value=self.title_of(app.method))
            n = int(app.params.get("n", 3))
            g["n"] = gui.add_slider("SEAPoT n (closure steps)", min=1, max=max(n_max(app.scenario.file.target_world), n),
                                    step=1, initial_value=n)
            g["active_epsilon"] = gui.add_slider("SEAPoT active exploration (epsilon)", min=0.0, max=1.0, step=0.01,
                                                 initial_value=float(app.params.get("active_epsilon", 0.0)))
            g["compare"] = gui.add_checkbox(f"Side by side: {method_title(app.compare_with)} as a ghost",
                                            initial_value=app.compare)
            g["apply"] = gui.add_button("Apply and restart")
            gui.add_markdown("*Mode* is which policy chose the agent's last action: **source** (the source "
                             "policy), **explore** (exploring a sub-space), **local** (a solved local policy), "
                             "**learn** (no transfer), **manual** (you).")
            with gui.add_folder("Edit"):
                g["click"] = gui.add_dropdown("Click does", ("drop obstacle", "remove block"),
                                              initial_value="drop obstacle")
                gui.add_markdown("Click a floor cell to drop an obstacle; **shift-click** a block to remove it. "
                                 "Obstacles on the task's landmarks, or that cut the agent off from them, are "
                                 "refused.")
        with tabs.add_tab("Plots") as plots_tab:
            g["plots_tab"] = plots_tab
            g["watch"] = gui.add_dropdown("Change plot shows", ("last change, else current", "current state"),
                                          initial_value="last change, else current")
            app.display.add_reward_plot(in_plots_tab=True)
            g["change_plot"] = gui.add_uplot(
                (np.zeros(1), np.zeros(1), np.zeros(1)),
                ({"label": "visit"}, {"label": "sensor", "stroke": "#d22", "width": 2, "scale": "d"},
                 {"label": "P(change)", "stroke": "#23d", "width": 2, "scale": "p"}),
                title="Watched state", scales={"x": {"time": False}, "p": {"range": [0, 1], "auto": False},
                                               "d": {"auto": True}},
                axes=({"incrs": INTEGER_INCRS}, {"scale": "d", "label": "sensor", "size": 56},
                      {"scale": "p", "side": 1, "label": "P(change)"}),
                aspect=1.6)
        self._wire()

    def _wire(self) -> None:
        app, g = self.app, self.gui

        @g["play"].on_click
        def _(_) -> None:
            app.pause() if app.playing else app.play()

        @g["step"].on_click
        def _(_) -> None:
            app.pause()
            app.step(1)

        @g["reset"].on_click
        def _(_) -> None:
            self.restart_from_gui(app.scenario, app.method, app.params, app.compare)

        @g["speed"].on_update
        def _(_) -> None:
            app.speed = g["speed"].value  # clamped (and checked before: web.guard.check_value)

        @g["pause_on_change"].on_update
        def _(_) -> None:
            app.pause_on_change = bool(g["pause_on_change"].value)

        @g["apply"].on_click
        def _(_) -> None:
            label, title = g["scenario"].value, g["method"].value
            if label not in self.choices or title not in self.method_titles:  # the menus' own options only
                app.note(f"refused: scenario {label!r} / method {title!r} is not on the menu")
                return
            params = {"n": int(g["n"].value), "active_epsilon": float(g["active_epsilon"].value)}
            try:
                scenario = app.scenario if scenario_label(app.scenario) == label else \
                    resolve_scenario(self.choices[label])
            except ConfigError as exc:
                app.note(f"cannot load the scenario: {exc}")
                return
            self.restart_from_gui(scenario, self.method_titles[title], params, bool(g["compare"].value))

        for key in LayerToggles.__dataclass_fields__:
            handle = g[f"layer_{key}"]
            handle.on_update(lambda _, key=key, handle=handle: app.scene.set_toggles(**{key: handle.value}))

        @g["top_down"].on_update
        def _(_) -> None:
            app.top_down = bool(g["top_down"].value)
            app.camera.frame()

        @g["follow"].on_update
        def _(_) -> None:
            app.follow = bool(g["follow"].value)
            app.camera.refollow()
            app.camera.follow_agent()

        @g["frame"].on_click
        def _(_) -> None:
            app.camera.frame()

        for what, _, hotkeys in KEYS:
            g[f"key_{what}"].on_click(lambda _, what=what: app.manual(what))
            for key in hotkeys:
                command = app.server.gui.add_command(f"Agent: {what}", hotkey=key)
                command.on_trigger(lambda _, what=what: app.manual(what))
                g[f"command_{key}"] = command

        g["watch"].on_update(lambda _: app.display.mark_plots())

    def _scenario_choices(self) -> dict[str, str]:
        """Menu label -> what `resolve_scenario` takes: the houses as built, then scenarios/*.toml."""
        choices = {name: name for name in house_scenarios()}
        for path in scenario_files():
            choices[f"file: {Path(path).name}"] = path
        label = scenario_label(self.app.scenario)
        if label not in choices:
            choices[label] = self.app.scenario.name
        return choices

    def _method_choices(self) -> dict[str, str]:
        """Menu entry (the method's title) -> method name."""
        names = method_names()
        if self.app.method not in names:
            names = [self.app.method, *names]
        return {method_title(name): name for name in names}

    def title_of(self, method: str) -> str:
        return next((t for t, n in self.method_titles.items() if n == method), method_title(method))

    def restart_from_gui(self, scenario, method, params, compare=None) -> None:
        """A restart the page asked for: the newest asked for wins (`web.restarts`)."""
        self.app.restarts.ask(scenario, method, params, compare)

    def sync_setup(self) -> None:
        """After a restart: the reward plot's series and the n slider's range fit the new run."""
        app, g = self.app, self.gui
        if "n" in g:
            n = int(app.params.get("n", g["n"].value))
            g["n"].max = max(n_max(app.env.unwrapped.world), n)
            g["n"].value = n
        if "reward_plot" in g:
            app.display.add_reward_plot()

    def sync_play_button(self) -> None:
        b = self.gui.get("play")
        if b is not None:
            b.label = "Pause" if self.app.playing else "Play"

    def value(self, key: str, default):
        """The widget's value (`default` before the panel is built)."""
        h = self.gui.get(key)
        return h.value if h is not None else default

    def click_removes(self) -> bool:
        return self.value("click", "drop obstacle") == "remove block"
