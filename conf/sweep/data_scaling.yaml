# @package _global_
# Data scaling: the image heatmap and the regression head trained on the first 2k and 8k
# training samples (data.max_train_samples), MR sampler, val split, each for as many steps as
# the whole training set's run (data.fill_epoch: an epoch passes over the subset until it has
# drawn the whole split's number of samples, so the schedule is the same); the report's data_scaling
# figure plots their val MR_1 / MR_6 / minFDE_6 against the sample count, beside the oracle,
# with the table2_output runs of the same preset as the whole training set's point (32k at
# the medium preset: the same model, so it is not trained twice; run both sweeps).
#   python -m home_lab.train -m +sweep=data_scaling preset=medium   # needs 32,000 sequences
#   python -m home_lab.train -m +sweep=data_scaling data.max_train_samples=2000,8000,32000
sweep_name: data_scaling
data:
  fill_epoch: true
hydra:
  sweep:
    dir: multirun/data_scaling/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  sweeper:
    params:
      seed: "0"   # first: the outer loop, every job of a seed before the next seed
      data.max_train_samples: 2000,8000   # then the size: its two models train side by side
      head: heatmap,regression
  callbacks:
    job_status:
      _target_: home_lab.reporting.job_status.JobStatusCallback
