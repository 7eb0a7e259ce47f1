# Image bottleneck + heatmap decoder (the paper's model). HomeModel calls this partial with
# (in_channels, encoding_size).
_target_: home_lab.models.heads.HeatmapHead
_partial_: true
decoder_channels: [256, 128, 64, 32]
coord: true
prior_prob: 1.0e-4          # initial pixel value. The focal loss barely pushes a background pixel
                            # down (its gradient vanishes like p^3), so the background stays
                            # near this prior and, summed over every pixel, outweighs the peak:
                            # at demo scale (8 epochs, 200 test scenes) 1e-2 left 91% of the
                            # normalised mass farther than 5 m from truth and modes, 1e-4 23%
                            # (KMeans MR_6 86.5% -> 62%, MR_6 12.0% -> 12.5%, within noise)
width_mult: ${preset.width_mult}
sigma_m: 2.0               # training target: Gaussian of 2 m (the paper: 4 px at 0.5 m/px)
