csv:
  _target_: home_lab.loggers.AppendingCSVLogger   # appends when a run is resumed
  save_dir: ${run_dir}
  name: logs
  version: ""
