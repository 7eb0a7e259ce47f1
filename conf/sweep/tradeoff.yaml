# @package _global_
# Trade-off figure (minFDE_6 vs MR_6 for FDE L = 0..7): one trained image-heatmap model,
# evaluated once with `sampler=all` (the FDE pass records every L). The report draws the
# curve with the paper's leaderboard points.
#   python -m home_lab.train -m +sweep=tradeoff [experiment=demo|paper] [seed=0,1,2]
sweep_name: tradeoff
hydra:
  sweep:
    dir: multirun/tradeoff/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  sweeper:
    params:
      head: heatmap
      seed: "0"
  callbacks:
    job_status:
      _target_: home_lab.reporting.job_status.JobStatusCallback
