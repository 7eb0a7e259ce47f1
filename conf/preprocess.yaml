# python -m home_lab.preprocess data=argoverse1 data.root=... [data.preprocess.workers=8]
defaults:
  - data: synth
  - _self_

work_dir: ${hydra:runtime.cwd}
hydra:
  run:
    dir: outputs/preprocess/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
