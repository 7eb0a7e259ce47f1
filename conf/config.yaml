# Top-level HOME-lab config (python -m home_lab.train). Each group file is one object:
#   data      the LightningDataModule (its source, sample options, rasterizer: ${raster})
#   raster    the Rasterizer (input size, resolution, history channels)
#   model     the LightningModule, its network nested under `net` (home | completion |
#             constant_velocity); model=home takes its encoder and output head from
#   backbone  / head (heatmap | scalar_bottleneck | regression)
#   sampler   heatmap -> K endpoints (mr | fde | nms | kmeans | all)
#   schedule  the learning-rate scheduler of the trained models (step | onecycle)
#   trainer / logger / callbacks   Lightning's
# Scale and stage are separate choices: preset=demo|medium|paper (sizes of the world, the
# network and the epochs, in `preset.*`, and the schedule it selects), experiment=<stage>
# (e.g. completion); debug=fast shrinks any run for tests. One override level: defaults <-
# preset <- experiment <- debug <- command line.
#   python -m home_lab.train head=heatmap
#   python -m home_lab.train preset=paper data=argoverse1 data.root=/data/av1 trainer=gpu
defaults:
  - _self_
  - data: synth
  - raster: cpu
  - model: home
  - backbone: paper_cnn
  - head: heatmap
  - sampler: mr
  - schedule: step
  - trainer: cpu
  - logger: csv
  - callbacks: default
  - preset: demo
  - experiment: null
  - debug: null

task_name: train
seed: 0
work_dir: ${hydra:runtime.cwd}
run_dir: ${hydra:runtime.output_dir}
ckpt_path: null            # resume: continues epoch, optimiser and scheduler state exactly
resume: false              # true: in the same run_dir, keep a finished run, continue a stopped
                           # one from checkpoints/last.ckpt (the same config, else an error)
channels_last: false       # channels-last memory format for the network and its rasters
compile: false             # torch.compile the network (python -m bench.gpu measures it)

hydra:
  run:
    dir: runs/${task_name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
