# @package _global_
# Data scaling: the image heatmap and the regression head trained on the first 2k, 8k and 32k
# training samples (data.max_train_samples), MR sampler, val split; the report's data_scaling
# figure plots their val MR_1 / MR_6 / minFDE_6 against the sample count, beside the oracle.
#   python -m home_lab.train -m +sweep=data_scaling preset=medium   # needs 32,000 sequences
sweep_name: data_scaling
hydra:
  sweep:
    dir: multirun/data_scaling/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  sweeper:
    params:
      head: heatmap,regression
      data.max_train_samples: 2000,8000,32000
      seed: "0"
  callbacks:
    job_status:
      _target_: home_lab.reporting.job_status.JobStatusCallback
