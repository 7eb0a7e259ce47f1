# Evaluate a trained checkpoint with every sampler on one network pass:
#   python -m home_lab.evaluate ckpt_path=RUN sampler=all        # RUN's checkpoint chosen on val
#   python -m home_lab.evaluate ckpt_path=RUN/checkpoints/last.ckpt sampler=all
#   python -m home_lab.evaluate ckpt_path=RUN completion_ckpt=COMPLETION_RUN split=test
#   python -m home_lab.evaluate ckpt_path=... split=test submission.format=argoverse1
#   python -m home_lab.evaluate ckpt_path=RUN split=val sampler.kmeans_power=fit hydra.run.dir=VAL
#   python -m home_lab.evaluate ckpt_path=RUN split=test sampler.kmeans_power=fit calibration_from=VAL
#   python -m home_lab.evaluate ckpt_path=RUN split=test test_scenes=8000   # a larger test split
# It composes the training config (same groups: data=, raster=, model=, head=, preset=, ...);
# the training run's config.yaml next to the checkpoint, when present, supplies the data,
# raster and model sections (train_config: auto), except those set on the command line. Writes <run dir>/metrics.json (and calibration.png, predictions.npz,
# submission files when asked).
defaults:
  - config
  - override sampler: all
  - _self_

task_name: evaluate
ckpt_path: ???                # a .ckpt, or a training run folder: its best checkpoint on val
                              # (metrics.json), else checkpoints/last.ckpt (constant velocity: its run folder, or any path)
train_config: auto            # auto: <ckpt>/../../config.yaml if present | null | a path
completion_ckpt: null         # an experiment=completion checkpoint or run folder; null: the fallback below
completion_fallback: constant_acceleration   # or linear (see home_lab.evaluation.completion)
completion_pin_endpoint: true # the MLP's last position := the sampled endpoint (FDE/MR = the sampler's)
split: val                    # train | val | test
test_scenes: null             # N (split=test, a synthetic world): the world's first N test scenes, from a
                              # test-only world of the same options at <data.root>-test<N> (generated
                              # on first use; its first n_test are the training world's test split)
device: auto                  # auto (cuda if available) | cpu | cuda
limit_batches: null           # evaluate only the first N batches
oracle: auto                  # auto: the synthetic world's <split folder>/oracle.h5 (val, test) | null | a path
                              # (with observable.h5 beside it, the observable reference too)
save_predictions: false       # write predictions.npz (every label's endpoints, trajectories, probabilities)
calibration_from: null        # a val evaluation run dir: apply its calibration_fit powers (metrics.json
                              # samplers.<label>.calibrated, calibration_after); every run writes its own fit
evaluation:
  ks: [1, 6]                  # K of the headline metrics
  k_max: 10                   # MR_k / minFDE_k for k = 1..k_max
  exact_curve: false          # true: FDE / KMeans run again at k_max for their MR_k curve
                              # (false: their K-point run, MR_k = MR_K for k > K; MR / NMS are exact either way)
  probability_radius_m: 2.0   # trajectory probability = heatmap mass within this of its endpoint
  calibration_label: mr       # sampler whose endpoints the calibration uses
  calibration_bins: 10
  calibration_binning: quantile   # quantile (equal-count bins) | uniform (equal-width on [0, 1])
  kmeans_power_candidates: [1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0]   # tried by sampler.kmeans_power=fit
  step_s: 0.1                 # time between future steps (fallback completion)
submission:
  format: auto                # auto: the data set's format (Argoverse 1 h5 | Argoverse 2 parquet),
                              # written when the split has samples without a future (nothing to
                              # score) | null | argoverse1 (h5, 30 steps) | argoverse2 (parquet, 60 steps)
  sampler: mr                 # which sampler label's forecasts go into it (e.g. fde_L4)

hydra:
  run:
    dir: runs/${task_name}/${now:%Y-%m-%d_%H-%M-%S}
