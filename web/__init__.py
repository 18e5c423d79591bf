"""web: the live viser viewer. It draws the world and the agent's events and turns clicks into
world edits; it never computes RL itself.

`app` (`ViewerApp`, composing the parts: `network` and `guard` serving it safely, `runner`
the stepping thread, `edits` click edits, `camera`, `panel` the controls, `display` the status
and plots, `record` what the agent said; docs/viewer.md, "Architecture"), `ghost` (the
side-by-side R-MAX run), `scene` (scene nodes from events and edits: the house there, `figures`
the agent, `overlays` SEAPoT's layers, `palette` their colours), `readout` (the event log and the live numbers, from events), `legend`
(what every colour means), `checks` (edits that would break the task), `precompile` (numba kernels
run as Python while a second process compiles them; `warmup` the throwaway run that lists
them), `mesh` (the house as exposed voxel faces), `glb` /
`shapes` (unlit meshes through trimesh), `raycast` (which voxel, or the agent, a click hit),
`methods` (agents by method name), `scenarios` (what to run). Start it with `seapot serve
[SCENARIO]`; see docs/viewer.md.
"""
