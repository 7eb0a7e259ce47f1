# Image bottleneck + heatmap decoder (the paper's model). HomeModel calls this partial with
# (in_channels, encoding_size).
_target_: home_lab.models.heads.HeatmapHead
_partial_: true
decoder_channels: [256, 128, 64, 32]
coord: true
prior_prob: 1.0e-6          # initial pixel value (the logits' bias). The focal loss barely pushes
                            # a background pixel down (its gradient vanishes like p^3), so the
                            # background stays near this prior and, summed over the pixels,
                            # competes with the peak (per pixel, its share of the mass does not
                            # depend on the resolution: the peak's pixels scale the same way).
                            # Demo scale, 3 epochs, 200 test scenes, prior 1e-4 / 1e-5 / 1e-6:
                            # background (mass > 5 m from truth and modes) 12.8 / 8.7 / 0.6%;
                            # KMeans (power 1) val MR_6 68.5 / 63.0 / 32.0%; MR sampler test
                            # MR_6 38.5 / 39.5 / 30.0%, minFDE_6 2.25 / 2.50 / 1.98 m; endpoint
                            # NLL 5.22 / 5.78 / 5.40 nats (a floor is where the misses land)
                            # Medium, 4 epochs, 2,000 test scenes, one seed each (1e-4 with
                            # older code): background 29.8 -> 10.9% (training lifts it from the
                            # prior to about 11% and leaves it); KMeans MR_6 at power 1 57.3%
                            # (old, test) and 28.6% (new, val), at the val-chosen power 3 8.2%
                            # (new, test); MR sampler MR_6 5.8 -> 7.8% (not decided: one seed
                            # each, other code changes between the two runs)
width_mult: ${preset.width_mult}
sigma_m: 2.0               # training target: Gaussian of 2 m (the paper: 4 px at 0.5 m/px)
