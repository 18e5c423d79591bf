"""A scripted agent for tests: plays a fixed list of actions (a real agent, not a mock)."""


class Scripted:
    """Plays a fixed list of actions, then repeats the last one."""

    name, mode = "scripted", "source"

    def __init__(self, actions):
        self.actions, self.i = list(actions), 0

    def begin_episode(self, state, features, episode):
        self.i = 0

    def act(self, state):
        a = self.actions[min(self.i, len(self.actions) - 1)]
        self.i += 1
        return a

    def observe(self, *args):
        pass
