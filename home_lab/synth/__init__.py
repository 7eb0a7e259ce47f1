"""HOME-Synth: a synthetic Argoverse 1 world with an oracle of the true future distribution.

Public API:

* :func:`home_lab.synth.generate.generate` -- write a dataset (``map_files/``, ``train/``,
  ``val/``, ``test_obs/``, ``<split>/oracle.h5``); CLI ``python -m home_lab.synth``.
* :func:`home_lab.synth.world.build_world` -- the two cities (SYN grid, SYR roundabout +
  highway) and their packed lane table.
* :func:`home_lab.synth.sequences.simulate_batch` -- sequences in memory (tracks, snapshot).
* :func:`home_lab.synth.oracle.rollouts`, :func:`home_lab.synth.oracle.load_oracle` -- the
  oracle's re-simulated futures and their storage.
* :mod:`home_lab.synth.oracle_eval` -- oracle heatmap, greedy cover, modes, oracle MR_k /
  minFDE_k (also with the project's MR sampler), the multimodality report.

Modules: ``roads`` / ``cities`` (road network), ``map_writer`` (Argoverse 1 map files),
``lane_table`` (flat arrays), ``state`` / ``traffic`` (the simulator step, compiled with
numba) / ``interactions`` (zones and a numpy reference) / ``spawn``, ``sequences``,
``generate``, ``oracle``, ``oracle_eval``.
"""
