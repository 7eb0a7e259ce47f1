# @package _global_
# Shrinks any run to seconds (what the tests use): a tiny world, one epoch of two batches,
# no DataLoader workers.
#   python -m home_lab.train debug=fast data.root=/tmp/world
preset:
  world: {n_train: 24, n_val: 12, n_test: 8, oracle_rollouts: 16}
  batch_size: 4
  num_workers: 0
  max_epochs: 1
data:
  preprocess_workers: 1
trainer:
  limit_train_batches: 2
  limit_val_batches: 2
  log_every_n_steps: 1
