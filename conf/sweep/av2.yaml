# @package _global_
# The Argoverse 2 benchmark (5 s observed, 6 s predicted, the focal track; Argoverse 2 metric
# rules): the image-heatmap model and the regression model on the Argoverse 2 layout, by
# default the synthetic world written in it (data=synth_av2), then evaluated with sampler=all
# on its test split, whose futures it publishes (the report's AV2 table):
#   python -m home_lab.train -m +sweep=av2 [preset=demo|medium|paper] [seed=0,1,2]
#   python -m home_lab.train -m +sweep=av2 data=argoverse2 data.root=/data/av2   # the real one
sweep_name: av2
hydra:
  sweep:
    dir: multirun/av2/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  sweeper:
    params:
      seed: "0"   # first: the outer loop, every job of a seed before the next seed
      data: synth_av2
      head: heatmap,regression
  callbacks:
    job_status:
      _target_: home_lab.reporting.job_status.JobStatusCallback
