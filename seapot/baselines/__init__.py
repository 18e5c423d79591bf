"""The baselines SEAPoT is compared with (paper section 7), one module each.

- `ppr`: probabilistic policy reuse, PRQ-learning with pi-reuse (Fernandez and Veloso 2006).
- `bpr`: Bayesian policy reuse with BPR-EI over a library of source tasks (Rosman et al. 2016);
  the library and its observation model are in `library`.
- `reward_shaping`: policy transfer with a dynamic potential learned from the source policy
  (Brys et al. 2015).
- `dyna_q`: Dyna-Q (Sutton 1990), learning from scratch with model-based planning.

- `model_transfer`: the source model patched by observation, replanned globally.
- `no_transfer`: R-MAX learning the target from nothing ("rmax").
- `source_policy`: the source policy, never adapted ("source").

Each implements the driver's Agent protocol, has a `build` function, and is registered by
name in `seapot.registry`, next to "seapot".
"""
