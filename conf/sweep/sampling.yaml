# @package _global_
# Table III (sampling), the trade-off figure (minFDE_6 vs MR_6 for FDE L = 0..7) and the
# Table I layout: ONE trained image-heatmap model; every sampler is applied afterwards to its
# heatmaps by `python -m home_lab.evaluate ckpt_path=<job>/checkpoints/last.ckpt sampler=all`
# (NMS, KMeans, MR, FDE L=0..7; with completion_ckpt= for minADE and p-minADE), so the
# samplers never retrain.
#   python -m home_lab.train -m +sweep=sampling [preset=demo|medium|paper] [seed=0,1,2]
sweep_name: sampling
hydra:
  sweep:
    dir: multirun/sampling/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  sweeper:
    params:
      seed: "0"   # first: the outer loop, every job of a seed before the next seed
      head: heatmap
  callbacks:
    job_status:
      _target_: home_lab.reporting.job_status.JobStatusCallback
