# The paper's FDE sampler (Algorithm 2) from the MR points; L = iterations (Table III: 6,
# leaderboard: 4).
_target_: home_lab.samplers.samplers.FDESampler
k: 6
resolution_m: ${raster.resolution_m}
iterations: 6
radius_m: 1.8
sample_resolution_m: 0.25    # MR / FDE work on the heatmap upsampled to this (paper: 0.25 m/px)
neighbourhood_m: 3.0
