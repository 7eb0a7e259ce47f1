# @package data
name: synth
root: ${oc.env:HOME_LAB_DATA,${work_dir}/data}/synth   # where the generated world lives
map_dir: ${data.root}/map_files
generate: {n_train: 2000, n_val: 400, n_test: 100, seed: 0, oracle_rollouts: 256}
