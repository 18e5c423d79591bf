"""Restarts asked for from the page: the last one asked for wins, and the page says one is under
way ("restarting...").

A restart builds a new run (seconds: the source policy, the kernels) on the thread of the
widget that asked. Asked again meanwhile, the newer request replaces any that waits, and the
run being built is dropped instead of shown when a newer one is waiting (`ViewerApp.restart`'s
`superseded`), so Apply BPR then Dyna-Q ends with Dyna-Q running and the menu telling the truth.
"""

from __future__ import annotations

import threading

from seapot.exceptions import ConfigError
from web.methods import method_title
from web.safety import md_escape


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
