# Every table and figure of the paper in one command (sweeps/reproduce.py):
#   python sweeps/reproduce.py                                      # demo scale, synthetic world
#   python sweeps/reproduce.py scale=medium                         # hours on 2 CPU cores
#   python sweeps/reproduce.py scale=paper dataset=argoverse1 root=/data/av1 'train_overrides=["trainer=gpu"]'
#   python sweeps/reproduce.py only=[table2_output] seeds=[0,1,2] launcher=joblib
#   python sweeps/reproduce.py dry_run=true                         # print the commands
#   python sweeps/reproduce.py scale=medium resume=true             # go on where it stopped
#   python sweeps/reproduce.py scale=medium train=false test_scenes=8000   # re-score on 8,000 test scenes
scale: demo                 # the preset: demo | medium | paper
dataset: synth              # synth | synth_av2 | argoverse1 | argoverse2 (the data group)
root: null                  # the data set's folder (required for Argoverse)
seeds: [0]                  # the seeds of every sweep
only: [table2_output, modalities, av2]   # among table2_output, modalities, sampling, data_scaling, av2
                            # (av2: on the Argoverse 2 layout, synth_av2 beside synth; skipped on argoverse1)
launcher: basic             # basic | joblib | submitit (needs the slurm extra)
work: null                  # output folder of every run (null: multirun/reproduce/<scale>-<dataset>)
out: null                   # report folder (null: reports/ at demo scale, reports/<scale> else)
qualitative_scene: tests/fixtures/av2_sample/0a1e6f0a-1817-4a98-b02e-db8c9327d151  # the real AV2 panel (null: none)
train: true                 # false: run no training step; score the finished jobs and report
                            # (a finished piece re-scored; its runs' files stay as they are)
test_scenes: null           # N: score the synthetic world's first N test scenes (not the preset's
                            # n_test) into <work>/evaluate-test<N>; with train=false, a finished piece
                            # re-scored on a larger test split (the report reads the most scenes)
completion: true            # train the completion model (false: the evaluator's fallback)
dry_run: false              # print the commands only
resume: false               # true: keep finished runs and evaluations, continue stopped runs
                            # (the same options as the run that stopped)
train_overrides: []         # overrides for every training run, e.g. '["trainer.max_epochs=1"]'
sweep_overrides: []         # overrides for the sweeps only, e.g. '["head=heatmap,regression"]'
                            # (some of table2_output's jobs: the command line wins over a sweep's
                            # own hydra.sweeper.params)
pack: false                 # true: one piece of a reproduction run in pieces (each in its own
                            # work folder): the report also reads the pieces packed in <out>/runs
                            # and packs this one there (no checkpoints or data: commit it)

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
defaults:
  - _self_
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
