# rl-baselines3-zoo hyperparameters for every duck_env env: `duck-train --preset zoo`
# (the zoo's Swimmer-v5 settings). Use with the zoo's own commands:
#   python -m rl_zoo3.train --algo ppo --env duck_env/DuckSwim-v1 --gym-packages duck_env \
#       --conf-file agents/training/zoo/ppo.yml
# Physics can be set per env with env_kwargs (a nested dict of DuckConfig fields), e.g.
#   env_kwargs: {config: {rho: 1025.0}}
duck_env/DuckSwim-v1: &duckswim
  normalize: true
  n_envs: 4
  policy: 'MlpPolicy'
  n_timesteps: !!float 1e6
  n_steps: 1024
  batch_size: 256
  gamma: 0.9999
  gae_lambda: 0.98
  learning_rate: !!float 6e-4
  n_epochs: 10
  ent_coef: 0.0
  clip_range: 0.2
duck_env/DuckSwim-v0:
  <<: *duckswim
duck_env/DuckHeading-v1:
  <<: *duckswim
  gamma: 0.99
  gae_lambda: 0.95
duck_env/DuckWaypoint-v1:
  <<: *duckswim
  gamma: 0.99
  gae_lambda: 0.95
