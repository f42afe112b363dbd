# Deep Q-Learning through tianshou 2.0.1 with the paper's settings (schema: sim2real.agents.dqn_params.DQNParams).
name: dqn
train_episodes: 400           # the default of train.episodes for this algorithm
hidden_sizes: [128, 128]   # two hidden layers of ReLU units (the real robot used 16: algo=dqn_real)
eps_train: 0.1             # epsilon-greedy exploration while training
eps_test: 0.0              # epsilon in test episodes (0: greedy)
lr: 0.001                  # Adam learning rate
gamma: 0.9                 # discount factor
buffer_size: 20000         # replay buffer capacity, transitions
batch_size: 64             # transitions per gradient update
updates_per_step: 1        # gradient updates per environment step
learning_starts: 1         # transitions in the buffer before the first update
target_update_freq: 0      # gradient updates between target-network syncs; 0: no target network (plain DQN)
is_double: false           # Double DQN (needs a target network); the paper used plain DQN
huber_loss_delta: null     # null: MSE TD loss; a number: Huber loss with that delta
