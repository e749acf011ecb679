algo: ppo
env_id: duck_env/DuckHeading-v1
total_timesteps: 1000000
seed: 0
n_envs: 4
vec_env: native
torch_threads: 1
device: cpu
clock_period: null
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
env_kwargs:
  randomize: true
eval:
  freq: 20000
  episodes: 3
  final_episodes: 10
checkpoint_freq: 50000
init_from: agents/pretrained/ppo_duckheading_v1
hyperparams:
  policy: MlpPolicy
  n_steps: 1024
  batch_size: 256
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  n_epochs: 10
  ent_coef: 0.0
  clip_range: 0.2
command: duck-train --env-id duck_env/DuckHeading-v1 --init-from agents/pretrained/ppo_duckheading_v1
  --env randomize=true --hp gamma=0.99 --hp gae_lambda=0.95 --hp learning_rate=3e-4
  --run-dir runs/heading_randomized --no-progress-bar
num_timesteps: 1000000
