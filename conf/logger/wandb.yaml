# Weights & Biases. Offline unless you name a project and set WANDB_MODE=online (or log in):
#   python -m home_lab.train logger=wandb logger.wandb.project=home-lab logger.wandb.offline=false
wandb:
  _target_: lightning.pytorch.loggers.WandbLogger
  save_dir: ${run_dir}
  project: home-lab
  name: ${oc.select:experiment_name,null}
  offline: true
  id: ${run_id:${run_dir}}   # the run folder's: resuming into it continues the W&B run
  resume: allow
  log_model: false
csv:
  _target_: home_lab.loggers.AppendingCSVLogger   # appends when a run is resumed
  save_dir: ${run_dir}
  name: logs
  version: ""
