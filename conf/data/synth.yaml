# The built-in synthetic world (HOME-Synth, Argoverse 1 format), generated on first use
# into ${data.root} (set HOME_LAB_DATA to move it), then preprocessed like Argoverse 1.
name: synth
root: ${oc.env:HOME_LAB_DATA,${work_dir}/data}/synth
map_dir: ${data.root}/map_files
cache_root: ${data.root}/cache
num_history: 20
num_future: 30
max_agents: 32
generate: {n_train: 2000, n_val: 400, n_test: 100, seed: 0, oracle_rollouts: 256, workers: 2}
source:
  _target_: home_lab.data.sources.SynthSource
  root: ${data.root}
  n_train: ${data.generate.n_train}
  n_val: ${data.generate.n_val}
  n_test: ${data.generate.n_test}
  seed: ${data.generate.seed}
  oracle_rollouts: ${data.generate.oracle_rollouts}
  workers: ${data.generate.workers}
  num_history: ${data.num_history}
  lane_width_m: 3.8
sample_options:
  _target_: home_lab.data.preprocess.SampleOptions
  max_agents: ${data.max_agents}
  map_radius_m: 80.0
  neighbour_radius_m: 100.0
preprocess:
  splits: [train, val, test]
  workers: 2
  shard_size: 1000
  on_error: raise           # the generated world has no bad sequences: any error is a bug
