# The root of the config tree. The schema (types, defaults) lives in Python
# (torchgf.experiments.runner.RunConfig and each experiment's Config); YAML only selects and overrides.
defaults:
  - run_schema
  - experiment: exp1_body_schema
  - debug: null
  # sweeps (-m) run in parallel over the local cores; clusters: hydra/launcher=slurm or ray
  - override hydra/launcher: joblib
  - _self_

hydra:
  job:
    chdir: false
  # the runner writes .hydra/ itself once it holds the run folder's lock (torchgf.experiments.run_folder),
  # so a run refused for a folder in use cannot overwrite the record of the run that owns it
  output_subdir: null
  callbacks:
    run_folder:
      _target_: torchgf.cli.RunFolderCheck
