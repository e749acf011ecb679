"""Training: the run config, its VecEnvs, SB3 (train, warm start, resume, export) and
RLlib engines, callbacks, run files, behaviour cloning, the zoo's hyperparameters."""
