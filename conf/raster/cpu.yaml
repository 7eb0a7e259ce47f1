# CPU preset for the demo and tests: 112 x 112 px at 1 m/px (+-56 m, the paper's range),
# 10 history steps drawn every 2nd observed step (the same 2 s at 5 Hz): 5 + 2 * 10 = 25
# channels. Output: (25, 112, 112) uint8.
_target_: home_lab.raster.rasterizer.Rasterizer
size_px: 112
resolution_m: 1.0
num_history: 10
history_stride: 2
channel_dropout_p: 0.1
agent_length_m: 4.5
agent_width_m: 2.0
min_motion_m: 0.1
boundary_thickness_px: 1
centerline_thickness_px: 1
hue_bins: 64
subpixel_bits: 4
