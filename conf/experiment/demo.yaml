# @package _global_
# The demo: a small synthetic world and the CPU-sized model, a few minutes on 2 cores.
#   python -m home_lab.train experiment=demo      (make demo runs this, then a report)
task_name: demo
data:
  root: ${oc.env:HOME_LAB_DATA,${work_dir}/data}/synth_demo
  generate: {n_train: 800, n_val: 200, n_test: 50, seed: 0, oracle_rollouts: 64, workers: 2}
datamodule:
  batch_size: 16
  num_workers: 2
trainer:
  max_epochs: 3
module:
  scheduler:
    milestones: [2]
