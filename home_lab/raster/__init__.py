"""Rasterisation: the pixel geometry (:mod:`geometry`), the channel layout (:mod:`channels`),
the :class:`~home_lab.raster.rasterizer.Rasterizer` and the agent-history tensor
(:mod:`agents`). Import the submodules directly; this package imports nothing (geometry users
need not load OpenCV)."""
