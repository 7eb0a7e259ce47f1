# @package _global_
# Table II (output representation): one training run per head, MR sampler, val split.
#   python -m home_lab.train -m +sweep=table2_output [preset=demo|medium|paper] [seed=0,1,2]
#   python -m home_lab.train -m +sweep=table2_output hydra/launcher=joblib   # parallel jobs
# Rows: scalar bottleneck + regression / scalar bottleneck + heatmap / image + heatmap.
sweep_name: table2_output
hydra:
  sweep:
    dir: multirun/table2_output/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  sweeper:
    params:
      seed: "0"   # first: the outer loop, every job of a seed before the next seed
      head: heatmap,regression,scalar_bottleneck
  callbacks:
    job_status:
      _target_: home_lab.reporting.job_status.JobStatusCallback
