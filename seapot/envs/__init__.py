"""seapot's view of environments: the one contract (`contract`), and adapters for env families
that need one (`minigrid`, behind the `minigrid` extra). See docs/envs.md."""

from seapot.envs.contract import EnvContract, Sensor, contract, find, wrapper_chain

__all__ = ["EnvContract", "Sensor", "contract", "find", "wrapper_chain"]
