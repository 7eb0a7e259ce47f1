# The report (home_lab/report.py): python -m home_lab.report [key=value ...]
#   python -m home_lab.report runs=[multirun,runs] out=reports qualitative=false
defaults:
  - _self_
  - override hydra/job_logging: none    # no <job>.log file
  - override hydra/hydra_logging: none

runs: [multirun, runs]    # folders holding run directories (searched recursively)
out: reports              # the report folder
qualitative: true         # draw the qualitative panels (loads one heatmap checkpoint)
scenes: [0, 1, 2]         # validation scene indices of those panels
qualitative_scene: null   # an Argoverse 2 scenario folder drawn beside them (null: none)
pack: false               # true: copy what the report read of each finished run (no checkpoints
                          # or data) to <out>/runs/, which runs=<out>/runs rebuilds it from:
                          #   python -m home_lab.report runs=multirun/reproduce/medium-synth out=reports/medium pack=true

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
  help:
    app_name: home_lab.report
    template: |-
      python -m home_lab.report [key=value ...]: the paper's tables (LaTeX), figures and a
      README from the runs' metrics.json files.

      Options (conf/report.yaml):
        runs=[DIR,...]           folders holding run directories (default [multirun,runs])
        out=DIR                  the report folder (default reports)
        qualitative=BOOL         draw the qualitative panels of one heatmap run (default true)
        scenes=[I,...]           its validation scene indices (default [0,1,2])
        qualitative_scene=DIR    an Argoverse 2 scenario folder drawn beside them (default null)
        pack=BOOL                copy what it read of each finished run to OUT/runs/ (no
                                 checkpoints or data; runs=OUT/runs rebuilds it; default false)

      Example:
        python -m home_lab.report runs=[multirun,runs] out=reports qualitative=false

      == Config ==
      $CONFIG
