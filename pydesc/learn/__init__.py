"""Learning: the paper's Q-networks, batch Sarsa, replay memory, rollouts and runs (DESIGN.md §6)."""
