# Probability-weighted KMeans over the pixel centres, from the NMS points (Table III baseline).
_target_: home_lab.samplers.samplers.KMeansSampler
k: 6
resolution_m: ${raster.resolution_m}
iterations: 10
radius_m: 1.8
power: 1.0                   # pixels weighted by heatmap^power: 1 the paper's; a number; or fit:
                             # chosen on val (evaluate split=val: the lowest KMeans MR_6 among
                             # evaluation.kmeans_power_candidates), applied on test by calibration_from
# (background mass pulls the centroids off the modes: with the heads' old prior 1e-4 it was
#  13-30%, and on the 4-epoch medium model's test split KMeans MR_6 was 57.3% at power 1, 11.4%
#  at 2, 7.4% at 3, the MR sampler's 5.8%; with prior 1e-6 the demo model keeps 0.6%, and
#  power 1 is as good as any on val)
