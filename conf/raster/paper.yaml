# The paper's input raster: 224 x 224 px at 0.5 m/px (+-56 m), 45 channels =
# 5 map (drivable, boundaries, centerline heading as HSV colour on 3) + 20 target + 20 others.
# Channel layout: home_lab/raster/channels.py. Output: (45, 224, 224) uint8.
_target_: home_lab.raster.rasterizer.Rasterizer
size_px: 224
resolution_m: 0.5
num_history: 20            # drawn steps (one channel each for the target and the others)
history_stride: 1          # steps between drawn steps (Argoverse 2: 50 observed; 1 draws the last 2 s)
channel_dropout_p: 0.1     # train-time augmentation (the dataset passes an rng only in training)
agent_length_m: 4.5
agent_width_m: 2.0
min_motion_m: 0.1          # per-step displacement that defines a heading (1 m/s at 10 Hz)
boundary_thickness_px: 1
centerline_thickness_px: 1
hue_bins: 64
subpixel_bits: 4
