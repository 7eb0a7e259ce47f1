# Pictures of HOME-lab inputs (home_lab/viz.py): python -m home_lab.viz [key=value ...]
#   python -m home_lab.viz out=reports/raster_synthetic.png
#   python -m home_lab.viz source=av1 path=tests/fixtures/av1/val/data/1.csv map_dir=tests/fixtures/av1/map_files raster=cpu out=av1.png
defaults:
  - raster: paper         # the rasterizer (conf/raster/: paper | cpu); raster.<field>=... too
  - _self_
  - override hydra/job_logging: none    # no <job>.log file
  - override hydra/hydra_logging: none

what: raster              # raster: the raster input of one sample
source: synthetic         # synthetic (built-in scene) | av2 (scenario folder) | av1 (sequence CSV)
path: null                # the AV2 scenario folder or AV1 sequence CSV (source=av2 | av1)
map_dir: null             # the Argoverse 1 map_files/ folder (source=av1)
raster_yaml: null         # a raster yaml file outside conf/ (replaces the raster group)
seed: 0                   # the synthetic scene's seed
out: raster.png           # the PNG written (parent folders are created)

hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
  help:
    app_name: home_lab.viz
    template: |-
      python -m home_lab.viz [key=value ...]: draw a picture of a HOME-lab input (a PNG).

      Options (conf/viz.yaml):
        what=raster          the picture: raster (the raster input of one sample)
        source=NAME          synthetic (the built-in scene, default) | av2 | av1
        path=PATH            the AV2 scenario folder or the AV1 sequence CSV
        map_dir=PATH         the Argoverse 1 map_files/ folder (source=av1)
        raster=NAME          the rasterizer config: paper (default) | cpu; raster.FIELD=VALUE
        raster_yaml=FILE     a raster yaml file outside conf/ (replaces raster=)
        seed=N               the synthetic scene's seed (default 0)
        out=FILE             the PNG written (default raster.png)

      Example:
        python -m home_lab.viz source=av2 path=tests/fixtures/av2_sample/0a1e6f0a-1817-4a98-b02e-db8c9327d151 out=reports/raster_av2_sample.png

      == Config ==
      $CONFIG
