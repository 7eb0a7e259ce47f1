# Probability-weighted KMeans over the pixel centres, from the NMS points (Table III baseline).
_target_: home_lab.samplers.samplers.KMeansSampler
k: 6
resolution_m: ${raster.resolution_m}
iterations: 10
radius_m: 1.8
power: 1.0                   # pixels weighted by heatmap^power (1: the paper's; > 1 sharpens)
