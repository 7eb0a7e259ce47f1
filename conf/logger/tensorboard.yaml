tensorboard:
  _target_: lightning.pytorch.loggers.TensorBoardLogger
  save_dir: ${run_dir}
  name: tensorboard
  version: ""
csv:
  _target_: lightning.pytorch.loggers.CSVLogger
  save_dir: ${run_dir}
  name: logs
  version: ""
