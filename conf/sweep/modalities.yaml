# @package _global_
# Modalities figure: the regression head trained with k modes (k in {1, 3, 6, 10} by default),
# against one heatmap model sampled at the same k (from its `sampler=all` evaluation).
# Validation reports MR / minFDE at 1, 3, 6 and 10 (k above a model's K keeps all K modes).
#   python -m home_lab.train -m +sweep=modalities [preset=demo|medium|paper] [head.num_modes=1,2,4]
sweep_name: modalities
model:
  val_ks: [1, 3, 6, 10]
hydra:
  sweep:
    dir: multirun/modalities/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  sweeper:
    params:
      seed: "0"   # first: the outer loop, every job of a seed before the next seed
      head: regression
      head.num_modes: 1,3,6,10
  callbacks:
    job_status:
      _target_: home_lab.reporting.job_status.JobStatusCallback
