"""Data layer: format readers (:mod:`home_lab.data.sources`) and the sample pipeline.

No model logic lives here. Modules:

* ``sources/`` -- Argoverse 1, Argoverse 2 and synthetic-world readers (files -> Scene);
* ``sample`` -- Scene (city frame) -> AgentSample (target frame, nearest neighbours);
* ``lanes`` -- lane geometry shared by the map readers and the cache;
* ``cache`` -- shard files of encoded samples; ``preprocess`` -- a split -> cache shards;
* ``dataset`` -- cached samples -> model inputs, augmentation, collation; ``sampler`` --
  the training order, with the epoch that seeds each augmentation draw;
* ``datamodule`` -- the LightningDataModule; ``errors`` -- :class:`DataError`.
"""
