algo: ppo
env_id: duck_env/DuckSwim-v2
total_timesteps: 1000000
seed: 3
n_envs: 64
vec_env: native
torch_threads: 1
device: cpu
clock_period: null
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
env_kwargs: {}
eval:
  freq: 20000
  episodes: 1
  final_episodes: 10
  background: true
checkpoint_freq: 100000
init_from: null
stagger_episodes: true
adaptive_lr:
  target_kl: 0.01
  min_lr: 1.0e-05
  max_lr: 0.01
preset: fast
stop: null
curriculum: null
hyperparams:
  policy: MlpPolicy
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.001
  gamma: 0.99
  gae_lambda: 0.95
  max_grad_norm: 1.0
  ent_coef: 0.0
  clip_range: 0.2
command: null
