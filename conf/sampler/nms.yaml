# Pixel ranking with 1.8 m non-maximum suppression (Table III baseline).
_target_: home_lab.samplers.samplers.NMSSampler
k: 6
resolution_m: ${raster.resolution_m}
radius_m: 1.8
