# The paper's MR sampler (Algorithm 1): greedy disk-mass maximisation at 0.25 m/px.
_target_: home_lab.samplers.samplers.MRSampler
k: 6
resolution_m: ${raster.resolution_m}
radius_m: 1.8
sample_resolution_m: 0.25    # MR / FDE work on the heatmap upsampled to this (paper: 0.25 m/px)
