# Top-level HOME-lab config: entry points compose it (one override level:
# defaults <- experiment <- command line).
defaults:
  - data: synth
  - _self_

seed: 0
work_dir: ${hydra:runtime.cwd}
