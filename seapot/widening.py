"""When what the agent knows is not enough: hope, nearest first, that what the source ruled out
is open (not in the paper; issue 19's "a passage closed while another opens").

The target model (`seapot.target_model`) learns an added obstacle by patching. But a change
can also take something away where the source had a wall: then the patched model says the
goal cannot be reached, or is worth far less than the source promised, and no signal ever
makes the agent try the wall again. Here that shortfall is the signal: at a state where the
model's value has fallen more than `loss` of the source value's span below the source value,
the pairs of the n-step closure that the source saw stay put (a wall, furniture) are hoped
open, leading where the env's `successor_if_open` says they would, to the ground on the other
side (`TargetModel.hope`). The
greedy policy of the model then tries the nearest ones whose hope could still pay; each
one tried is settled (blocked: its source row is back; open: it is patched). When every hope
of the ring is settled and the value is still short, n grows by one, up to `n_max`: the
closure widens ring by ring, nearest first. When one is found open, the hopes left are
withdrawn (the value is checked again, free of hopes, at the next change). The same rings, started with a small probability anywhere, are the default's
active exploration: shortcuts out of the sensor's sight.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from seapot.subspace import Reachability, closure
from seapot.target_model import TargetModel

SuccessorIfOpen = Callable[[np.ndarray, int], np.ndarray]  # (states, action) -> states, -1: none


class Widening:
    """Rings of hoped-open pairs around a state whose value fell short of the source's.

    Args:
        model: the target model whose pairs are hoped open.
        reach: the source's reachability (closures).
        source_value: V_S, what the source promised.
        actions: A'.
        successor_if_open: the env's `successor_if_open` (where a ruled-out move would go).
        loss: the shortfall, as a fraction of V_S's span, that says the knowledge is not enough.
        n, n_max: the first ring's closure size, and the largest.
        grow: the next ring is drawn when, even with the hopes left, the value where the agent
            stands is short by more than this fraction of the span, n steps after the last
            (0.25: the two-rooms opening of benchmarks/agent.py is found in a first episode of
            -43 on average over 6 seeds, against -93 waiting on `patience` alone).
        patience: steps without a hope tried after which the hopes left are taken as not
            worth going for, and the next ring is drawn.

    Attributes:
        centre: where the current rings are drawn (None: none).
        n: the current ring's closure size.
        pending: the pairs hoped and not yet tried.
        tried: pairs tried, blocked or open; never hoped again.
        rings: how many rings were drawn in all.
    """

    def __init__(self, model: TargetModel, reach: Reachability, source_value: np.ndarray, actions: np.ndarray,
                 successor_if_open: SuccessorIfOpen, *, loss: float, n: int, n_max: int,
                 grow: float = 0.25, patience: int = 20) -> None:
        self.model, self.reach, self.actions = model, reach, np.asarray(actions, dtype=np.int64)
        self.source_value = np.asarray(source_value, dtype=np.float64)
        self.successor_if_open = successor_if_open
        visited = model.visited
        span = float(np.ptp(self.source_value[visited])) if visited.any() else 1.0
        self.span = span if span > 0 else 1.0
        self.threshold = loss * self.span
        self.grow = grow
        self.n0, self.n_max = int(n), int(n_max)
        self.idle = 0  # steps since a hope was last settled
        self.patience = patience
        self.centre: int | None = None
        self.n = self.n0
        self.forced = False
        self.pending: set[tuple[int, int]] = set()
        self.tried: set[tuple[int, int]] = set()
        self.rings = 0

    def short(self, state: int, loss: float | None = None) -> bool:
        """Whether the model's value at `state` is far below what the source promised there
        (by more than `loss` of the span; default: the loss that starts rings)."""
        threshold = self.threshold if loss is None else loss * self.span
        return bool(self.model.visited[state]) and \
            self.source_value[state] - self.model.value[state] > threshold

    def check(self, state: int) -> bool:
        """Start rings at `state` if its value fell short (and no shortfall is being searched:
        an active ring gives way)."""
        if (self.centre is None or self.forced) and self.short(state):
            return self.start(state)
        return False

    def start(self, state: int, forced: bool = False, n: int | None = None) -> bool:
        """Draw rings at `state` (`forced`: one ring, of `n` or n_max, whatever the value:
        active exploration, or the sensor seeing farther; each wall worth it is tried once).
        Returns whether any pair was hoped."""
        if self.centre is not None:
            if forced and not self.forced:
                return False  # a shortfall is being searched: it goes on
            self.stop()
        self.centre, self.forced = int(state), forced
        self.n = (self.n_max if n is None else int(n)) if forced else self.n0
        return self._ring()

    def observe(self, s: int, a: int, s2: int) -> None:
        """After the model saw (s, a) -> s2: settle its hope, then widen or stop."""
        hoped, opened = self.model.hoped, False
        if self.pending and any(not hoped[p] for p in self.pending):  # settled, in any task slice
            settled = {p for p in self.pending if not hoped[p]}
            self.pending -= settled
            self.tried |= settled
            opened = any(self.model.patched[p] for p in settled)
            self.idle = 0
        if self.centre is None:
            return
        if opened:  # a way the source ruled out is open: the other hopes are withdrawn
            self.stop()
        elif not self.pending:  # the value is free of hopes again: still short?
            if self.forced or not self.short(self.centre):
                self.centre = None
            else:
                self.n += 1
                self._ring()
        elif (self.forced or self.n >= self.n_max) and self.idle > self.patience:
            self.stop()  # the hopes left are not taken up, and there is no wider ring to draw
        elif not self.forced and self.n < self.n_max and (
                (self.short(s2, self.grow) and self.idle >= self.n) or self.idle > self.patience):
            # even with the hopes left, the value here is short (and the agent had n steps to
            # go for them): they are not worth going for
            self.n += 1
            self.idle += 1
            self._ring()
        else:
            self.idle += 1

    def stop(self) -> None:
        """Withdraw the hopes not yet tried."""
        for s, a in sorted(self.pending):
            self.model.unhope(s, a)
        self.pending.clear()
        self.centre = None

    def _beyond(self, states: np.ndarray, a: int) -> np.ndarray:
        """Where a hoped pair would lead: the state ahead if the source stood there, else (a wall
        one block thick) the state one further if the source stood there, else the state
        ahead as new ground (valued optimistically) if there is anything beyond it; -1
        otherwise. So a hope is worth what lies on the other side, and a wall with nothing
        behind it (the house's outer wall) is never hoped."""
        visited = self.model.visited
        t = np.asarray(self.successor_if_open(states, a), dtype=np.int64)
        ok = t >= 0
        through = np.full(t.shape, -1, np.int64)
        if ok.any():
            through[ok] = np.asarray(self.successor_if_open(t[ok], a), dtype=np.int64)
        standing = ok & visited[np.maximum(t, 0)]
        past = ok & ~standing & (through >= 0) & visited[np.maximum(through, 0)]
        inner = ok & ~standing & ~past & (through >= 0)
        return np.where(standing | inner, t, np.where(past, through, -1))

    def _ring(self) -> bool:
        """Hope the untried ruled-out pairs of the closure; grow n until some are found."""
        m = self.model
        while self.n <= self.n_max:
            states = closure(self.reach, self.centre, self.n, self.actions)
            states = states[m.visited[states]]
            hoped = []
            for a in self.actions.tolist():
                t = self._beyond(states, a)
                fresh = np.array([(int(x), a) not in self.tried for x in states], bool) if states.size else \
                    np.zeros(0, bool)
                keep = (t >= 0) & fresh & ~m.patched[states, a] & ~m.hoped[states, a]
                hoped += [(x, a) for x in m.hope(states[keep], a, t[keep])]
            self.rings += 1
            if hoped:
                self.pending.update(hoped)
                self.idle = 0
                return True
            if self.forced:
                break
            self.n += 1
        if self.pending and not self.forced:
            self.n = self.n_max  # nothing new to hope for: the hopes left stay until not taken up
            return False
        self.stop()  # nothing left to hope for within n_max
        return False
