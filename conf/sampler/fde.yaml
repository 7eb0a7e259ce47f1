# The paper's FDE sampler (Algorithm 2) from the MR points; L = iterations (Table III: 6,
# leaderboard: 4).
_target_: home_lab.samplers.samplers.FDESampler
k: 6
resolution_m: ${raster.resolution_m}
iterations: 6
radius_m: 1.8
upsample: 2
neighbourhood_m: 3.0
