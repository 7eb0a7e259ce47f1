# Top-level HOME-lab config; entry points compose it. One override level:
# defaults <- experiment <- command line. Defaults: synthetic world, CPU-sized model.
#   python -m home_lab.train head=heatmap
#   python -m home_lab.train experiment=paper data=argoverse1 data.root=/data/av1 trainer=gpu
defaults:
  - _self_                 # first: the groups and the experiment below override these values
  - data: synth
  - raster: cpu
  - backbone: paper_cnn
  - head: heatmap
  - model: home_cpu
  - sampler: mr
  - trainer: cpu
  - logger: csv
  - callbacks: default
  - experiment: null

task_name: train
seed: 0
work_dir: ${hydra:runtime.cwd}
run_dir: ${hydra:runtime.output_dir}
ckpt_path: null            # resume: continues epoch, optimiser and scheduler state exactly
channels_last: false       # trainer=gpu sets it

datamodule:
  _target_: home_lab.data.datamodule.HomeDataModule
  source: ${data.source}
  cache_root: ${data.cache_root}
  sample_options: ${data.sample_options}
  max_agents: ${data.max_agents}
  num_future: ${data.num_future}
  batch_size: 32
  num_workers: 2
  preprocess_workers: ${data.preprocess.workers}
  shard_size: ${data.preprocess.shard_size}
  on_error: ${data.preprocess.on_error}
  augmentation:
    _target_: home_lab.data.dataset.Augmentation
    rotation_p: 0.5
    max_rotation_rad: 0.7853981633974483   # pi / 4

module:
  _target_: home_lab.lit_module.HomeLitModule
  _convert_: all           # plain lists in checkpoints (torch.load weights_only)
  model: ${model}
  sampler: ${sampler}
  output_resolution_m: ${raster.resolution_m}
  channels_last: ${channels_last}
  val_ks: [1, 6]
  optimizer:
    _target_: torch.optim.Adam
    _partial_: true
    lr: 1.0e-3
  scheduler:
    _target_: torch.optim.lr_scheduler.MultiStepLR
    _partial_: true
    milestones: [3, 6, 9, 13]
    gamma: 0.5

hydra:
  run:
    dir: runs/${task_name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
