# @package _global_
# Table III (sampling): ONE trained image-heatmap model; every sampler is applied afterwards
# to its heatmaps by `python -m home_lab.evaluate ckpt_path=<job>/checkpoints/best.ckpt
# sampler=all` (NMS, KMeans, MR, FDE L=0..7), so the samplers never retrain.
#   python -m home_lab.train -m +sweep=table3_sampling [experiment=demo|paper] [seed=0,1,2]
sweep_name: table3_sampling
hydra:
  sweep:
    dir: multirun/table3_sampling/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  sweeper:
    params:
      head: heatmap
      seed: "0"
  callbacks:
    job_status:
      _target_: home_lab.reporting.job_status.JobStatusCallback
