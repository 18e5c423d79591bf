"""Restarts: building a new run and showing it (`Restarts.restart`, the app's `restart`), and
the restarts asked for from the page: the last one asked for wins, and the page says one is
under way ("restarting...").

A restart builds a new run (seconds: the source policy, the kernels) on the thread of the
widget that asked. Asked again meanwhile, the newer request replaces any that waits, and the
run being built is dropped instead of shown when a newer one is waiting (`ViewerApp.restart`'s
`superseded`), so Apply BPR then Dyna-Q ends with Dyna-Q running and the menu telling the truth.
"""

from __future__ import annotations

import threading

from seapot.events import EventBus
from seapot.exceptions import ConfigError
from web.ghost import Ghost
from web.methods import method_title
from web.readout import RunReadout
from web.safety import md_escape
from web.scenarios import ViewerScenario
from web import precompile


class Restarts:
    """The restarts `app`'s pages ask for, one at a time, the newest winning."""

    def __init__(self, app) -> None:
        self.app = app
        self._lock = threading.Lock()
        self._wanted: tuple | None = None
        self._busy = False
        self.under_way: str | None = None  # what is being built, for the status

    @property
    def busy(self) -> bool:
        return self._busy

    def superseded(self) -> bool:
        """A newer restart waits: the one being built should not be shown."""
        return self._wanted is not None

    def ask(self, scenario, method: str, params: dict, compare: bool | None = None) -> None:
        """Restart with these settings, after (or instead of) any restart under way."""
        with self._lock:
            self._wanted = (scenario, method, params, compare)
            if self._busy:
                return  # the thread building a run takes this one next
            self._busy = True
        done = False
        try:
            while True:
                with self._lock:
                    if self._wanted is None:
                        self._busy, self.under_way, done = False, None, True
                        break
                    request, self._wanted = self._wanted, None
                scenario, method, params, compare = request
                self.under_way = f"{method_title(method)} on {scenario.title}"
                self.app.display.refresh(force=True)
                try:
                    self.app.restart(scenario, method, params, compare, superseded=self.superseded)
                except ConfigError as exc:
                    self.app.note(f"cannot restart: {exc}")
        finally:
            if not done:  # an unexpected failure: the next request may start afresh
                with self._lock:
                    self._busy, self._wanted, self.under_way = False, None, None
            self.app.display.refresh(force=True)
            self.app.runner.ensure()

    def status_line(self) -> str:
        """The status's line while a restart is under way ('' otherwise)."""
        return f"**restarting...** *{md_escape(self.under_way)}*  \n" if self.under_way else ""

    def restart(self, scenario: ViewerScenario | None = None, method: str | None = None,
                params: dict | None = None, compare: bool | None = None, superseded=None) -> bool:
        """Start over with a new agent of `method`, in the scenario's world with the visitor's
        edits in force made again (`web.keep`); returns whether the new run is now shown.

        `superseded()`, asked once the run is built: True drops it (a newer restart waits).

        Raises:
            ConfigError: from the factory, for an unknown method or bad parameters.
        """
        app = self.app
        scenario = scenario or app.scenario
        method = method or app.method
        params = {**app.params, **(params or {})}
        compare = app.compare if compare is None else compare
        # Built before taking the run lock: the page and the current run stay live meanwhile.
        if app.warm and app.agent_factory is None:  # never wait for numba: Python until compiled
            app.warmup_report = {"kernels": precompile.shared().start()}
        bus = EventBus()
        env, agent, driver, schedule = scenario.start(method, params, bus, app.agent_factory)
        ghost = Ghost.start(scenario, app.compare_with, params, on_episode=app.record.mark_dirty) if compare else None
        from seapot.envs.contract import contract

        with app.run_lock:
            if superseded is not None and superseded():
                env.close()
                if ghost is not None:
                    ghost.close()
                return False
            reframe = app.driver is None or scenario is not app.scenario
            same_house = app.driver is None or scenario.name == app.scenario.name
            if app.env is not None:
                app.env.close()
            if app.ghost is not None:
                app.ghost.close()
            app.scenario, app.method, app.params, app.compare = scenario, method, params, compare
            app.env, app.agent, app.bus, app.driver, app.schedule = env, agent, bus, driver, schedule
            app.ghost = ghost
            app.record.reset()
            app.readout = RunReadout(contract(env).n_states, app.state_text)
            bus.subscribe(app.record.on_event)
            bus.subscribe(app.readout)
            app.scene.bind(env, bus, agent)
            if reframe:
                app.camera.frame()
            if schedule is not None:
                with env.unwrapped.world.lock:
                    schedule.apply_due(driver)  # what the file scripts for before the first step
            kept = app.keeper.carry(env, ghost, same_house)
            driver.reset()
            app.scene.show_ghost(*((ghost.env.unwrapped, ghost.state) if ghost is not None else (None, None)))
            app.scene.show_state(driver.state)
            app.scene.flush()
            app.record.record_reading(app.agent, driver.state, None)
            app.panel.sync_setup()
            app.record.mark_dirty()
            if kept:
                app.note(kept)
            app.display.refresh(force=True)
        return True
