# Preprocess a data set into the sample cache (the data group's source and sample options):
#   python -m home_lab.preprocess data=argoverse1 data.root=/data/av1 data.preprocess_workers=8
defaults:
  - config
  - _self_

task_name: preprocess
splits: [train, val, test]  # the splits to preprocess
hydra:
  run:
    dir: outputs/preprocess/${now:%Y-%m-%d_%H-%M-%S}
