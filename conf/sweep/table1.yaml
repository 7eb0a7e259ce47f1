# @package _global_
# Table I layout (K = 1 and K = 6 metrics of HOME with the FDE L=4 and MR samplers) on val:
# one trained image-heatmap model, evaluated with `sampler=all` and the trajectory completion
# model (`python -m home_lab.train model=completion`) for minADE and p-minADE / p-minFDE.
#   python -m home_lab.train -m +sweep=table1 [experiment=demo|paper] [seed=0,1,2]
sweep_name: table1
hydra:
  sweep:
    dir: multirun/table1/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  sweeper:
    params:
      head: heatmap
      seed: "0"
  callbacks:
    job_status:
      _target_: home_lab.reporting.job_status.JobStatusCallback
